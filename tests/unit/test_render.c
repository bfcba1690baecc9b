/*
** test_render.c: the direct-text prediction reply is byte for byte the
** document jansson writes for the same content.
*/
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "render.h"
#include "unit.h"

static char *jansson_prediction(const char *id, const double *t, const double *y, size_t n)
{
    size_t nonfinite = 0;
    json_t *doc = json_pack("{s:s, s:I, s:o, s:o}", "model_id", id, "n_points", (json_int_t)n, "t",
                            render_array(t, n, &nonfinite), "y", render_columns(y, n, &nonfinite));
    json_object_set_new(doc, "nonfinite", json_integer((json_int_t)nonfinite));
    char *s = json_dumps(doc, RENDER_JSON_FLAGS);
    json_decref(doc);
    return s;
}

TEST(render_prediction_text_matches_jansson)
{
    enum { N = 200 };
    double t[N], y[4 * N];
    unsigned long long x = 88172645463325252ull;
    for (size_t k = 0; k < N; k++) {
        t[k] = (double)k * 0.05;
        for (int c = 0; c < 4; c++) {
            x ^= x << 13, x ^= x >> 7, x ^= x << 17;
            double u = (double)(x >> 11) / 9007199254740992.0;
            double scale = pow(10.0, (double)((int)(x % 61) - 30)); /* 1e-30 .. 1e30 */
            y[(size_t)c * N + k] = (u - 0.5) * scale;
        }
    }
    y[3] = 0.0, y[4] = -0.0, y[5] = 1.0, y[6] = 100.0, y[7] = 1e21, y[8] = 1e-7, y[9] = 5e-324;
    y[10] = NAN, y[11] = INFINITY, y[N + 1] = -INFINITY, y[12] = 123456789012345678.0;
    size_t len = 0, nonfinite = 0;
    char *ours = render_prediction_text("mdl_0123abcd", t, y, N, &len, &nonfinite);
    char *theirs = jansson_prediction("mdl_0123abcd", t, y, N);
    CHECK(ours && theirs);
    CHECK(nonfinite == 3 && len == strlen(ours));
    size_t i = 0;
    while (ours[i] && ours[i] == theirs[i]) i++;
    CHECK_MSG(ours[i] == theirs[i], "differ at byte %zu: ours ...%.40s, jansson ...%.40s", i,
              ours + (i > 20 ? i - 20 : 0), theirs + (i > 20 ? i - 20 : 0));
    free(ours);
    free(theirs);
}
