/*
** test_msg.c: the error-message formatter of core/ (msg.h).
*/
#include <string.h>

#include "msg.h"
#include "unit.h"

TEST(msg_format_conversions)
{
    char b[128];
    msg_format(b, sizeof b, "a %s b %d %u %ld %lld %llu %zu %% %08x", "str", -12, 7u, -3L,
               -9000000000LL, 18446744073709551615ull, (size_t)42, 0xbeefu);
    CHECK_MSG(strcmp(b, "a str b -12 7 -3 -9000000000 18446744073709551615 42 % 0000beef") == 0,
              "%s", b);
    msg_format(b, sizeof b, "%g %g %g %g %g %g", 0.0, 3.0, 1.44, -2.5e-7, 9.99996, 1e300);
    CHECK_MSG(strcmp(b, "0 3 1.440e+00 -2.500e-07 1.000e+01 1.000e+300") == 0, "%s", b);
    msg_format(b, 8, "%s", "truncate me");
    CHECK(strcmp(b, "truncat") == 0);
}
