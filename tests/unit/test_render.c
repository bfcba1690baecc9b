/*
** test_render.c: the direct-text prediction reply and the number writer
** under it (dtoa.c).
**
** The reply must be the document jansson builds for the same content: it
** is parsed back with jansson and compared value for value (json_equal
** compares reals exactly), and be byte for byte what the general writer,
** jtext_dumps, makes of that document. dtoa_shortest must read back to the very same
** double for every finite input (random bit patterns, random magnitudes,
** the edge cases), in %g's layout, and be no longer than "%.17g".
*/
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dtoa.h"
#include "jtext.h"
#include "render.h"
#include "unit.h"

static json_t *jansson_prediction(const char *id, const double *t, const double *y, size_t n)
{
    size_t nonfinite = 0;
    json_t *doc = json_pack("{s:s, s:I, s:o, s:o}", "model_id", id, "n_points", (json_int_t)n, "t",
                            render_array(t, n, &nonfinite), "y", render_columns(y, n, &nonfinite));
    json_object_set_new(doc, "nonfinite", json_integer((json_int_t)nonfinite));
    return doc;
}

static uint64_t test_xorshift(uint64_t *x)
{
    *x ^= *x << 13, *x ^= *x >> 7, *x ^= *x << 17;
    return *x;
}

TEST(render_prediction_text_is_the_jansson_document)
{
    enum { N = 200 };
    double t[N], y[4 * N];
    uint64_t x = 88172645463325252ull;
    for (size_t k = 0; k < N; k++) {
        t[k] = (double)k * 0.05;
        for (int c = 0; c < 4; c++) {
            uint64_t r = test_xorshift(&x);
            double u = (double)(r >> 11) / 9007199254740992.0;
            double scale = pow(10.0, (double)((int)(r % 61) - 30)); /* 1e-30 .. 1e30 */
            y[(size_t)c * N + k] = (u - 0.5) * scale;
        }
    }
    y[3] = 0.0, y[4] = -0.0, y[5] = 1.0, y[6] = 100.0, y[7] = 1e21, y[8] = 1e-7, y[9] = 5e-324;
    y[10] = NAN, y[11] = INFINITY, y[N + 1] = -INFINITY, y[12] = 123456789012345678.0;
    size_t len = 0, nonfinite = 0;
    char *ours = render_prediction_text("mdl_0123abcd", t, y, N, &len, &nonfinite);
    CHECK(ours != NULL);
    CHECK(nonfinite == 3 && len == strlen(ours));
    json_error_t jerr;
    json_t *parsed = json_loadb(ours, len, JSON_REJECT_DUPLICATES, &jerr);
    CHECK_MSG(parsed != NULL, "reply is not JSON: %s at %d", jerr.text, jerr.position);
    json_t *want = jansson_prediction("mdl_0123abcd", t, y, N);
    CHECK(json_equal(parsed, want));
    char *via_tree = jtext_dumps(want, NULL); /* the general writer, byte for byte */
    CHECK_MSG(via_tree && strcmp(ours, via_tree) == 0,
              "differs from jtext_dumps of the same document");
    free(via_tree);
    /* -0.0 keeps its sign, reals stay reals */
    const json_t *x0 = json_object_get(json_object_get(parsed, "y"), "x");
    CHECK(json_is_real(json_array_get(x0, 4)) && signbit(json_real_value(json_array_get(x0, 4))));
    CHECK(json_is_real(json_array_get(x0, 5)));
    json_decref(parsed);
    json_decref(want);
    free(ours);
}

/* One value: reads back bit for bit, fits, is no longer than %.17g. */
static int test_dtoa_one(double v)
{
    char s[DTOA_BUF + 8], ref[40];
    memset(s, 'X', sizeof s);
    int n = dtoa_shortest(v, s);
    double back = strtod(s, NULL);
    int r = snprintf(ref, sizeof ref, "%.17g", v);
    return n > 0 && n < DTOA_BUF && (size_t)n == strlen(s) && memcmp(&back, &v, sizeof v) == 0 &&
           n <= r + 2; /* + ".0" */
}

TEST(dtoa_reads_back_exactly)
{
    uint64_t x = 0x9E3779B97F4A7C15ull;
    long bad = 0, tried = 0;
    for (long i = 0; i < 400000; i++) {
        uint64_t r = test_xorshift(&x);
        double v;
        if (i & 1) {
            memcpy(&v, &r, sizeof v); /* any bit pattern: subnormals, huge, tiny */
        } else {
            double u = (double)(r >> 11) / 9007199254740992.0;
            v = u * pow(10.0, (double)((int)(test_xorshift(&x) % 40) - 20));
        }
        if (!isfinite(v)) continue;
        tried++;
        if (!test_dtoa_one(v) && bad++ < 3) {
            char s[DTOA_BUF];
            dtoa_shortest(v, s);
            CHECK_MSG(0, "%.17g written as %s", v, s);
        }
    }
    CHECK(bad == 0 && tried > 300000);
    const double edge[] = {
        DBL_MAX,   -DBL_MAX, DBL_MIN, 5e-324, 2.2250738585072009e-308, 9007199254740993.0, 0.1,
        1.0 / 3.0, 1e-300,   1e300,   4.35};
    for (size_t i = 0; i < sizeof edge / sizeof edge[0]; i++) CHECK(test_dtoa_one(edge[i]));
}

TEST(dtoa_layout)
{
    static const struct {
        double v;
        const char *text;
    } cases[] = {
        {0.0, "0.0"},
        {-0.0, "-0.0"},
        {1.0, "1.0"},
        {100.0, "100.0"},
        {-2.5, "-2.5"},
        {0.1, "0.1"},
        {123.456, "123.456"},
        {0.0001, "0.0001"},
        {0.000123, "0.000123"},
        {1e-5, "1e-5"},
        {1.5e-7, "1.5e-7"},
        {1e16, "10000000000000000.0"},
        {1e17, "1e17"},
        {1e21, "1e21"},
        {5e-324, "5e-324"},
        {DBL_MAX, "1.7976931348623157e308"},
        {1.0 / 3.0, "0.3333333333333333"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char s[DTOA_BUF];
        dtoa_shortest(cases[i].v, s);
        CHECK_MSG(strcmp(s, cases[i].text) == 0, "%.17g: got %s, want %s", cases[i].v, s,
                  cases[i].text);
    }
}

/* A document without reals is written byte for byte as jansson writes it
** (escapes, key order, integers, nesting); with reals it parses back equal. */
TEST(jtext_matches_jansson)
{
    json_t *doc = json_pack("{s:s, s:s, s:I, s:I, s:b, s:b, s:n, s:[], s:{}, s:[i, [s, {s:s}]]}",
                            "plain", "abc", "escapes", "q\" b\\ /\b\f\n\r\t\x01\x0b\x1f\x7f", "big",
                            (json_int_t)9007199254740993LL, "neg", (json_int_t)-42, "t", 1, "f", 0,
                            "nothing", "empty_array", "empty_object", "nested", 7,
                            "\xc3\xa9t\xc3\xa9 \xe2\x82\xac", "k\"ey", "v");
    CHECK(doc != NULL);
    json_object_set_new(doc, "unicode \xf0\x9f\x99\x82", json_string("\xe6\x97\xa5"));
    size_t len = 0;
    char *ours = jtext_dumps(doc, &len);
    char *theirs = json_dumps(doc, RENDER_JSON_FLAGS);
    CHECK(ours && theirs && len == strlen(ours));
    CHECK_MSG(strcmp(ours, theirs) == 0, "ours %s\njansson %s", ours, theirs);
    free(ours);
    free(theirs);
    /* reals: shortest text, same values */
    json_object_set_new(doc, "reals",
                        json_pack("[f, f, f, f, f]", 0.1, -0.0, 1e300, 5e-324, 1.0 / 3.0));
    ours = jtext_dumps(doc, &len);
    CHECK(ours != NULL);
    CHECK(strstr(ours, "[0.1,-0.0,1e300,5e-324,0.3333333333333333]") != NULL);
    json_error_t jerr;
    json_t *back = json_loadb(ours, len, JSON_REJECT_DUPLICATES, &jerr);
    CHECK_MSG(back && json_equal(back, doc), "does not parse back equal: %s", jerr.text);
    json_decref(back);
    free(ours);
    /* too deep is refused, not a stack overflow */
    json_t *deep = json_array(), *cur = deep;
    for (int i = 0; i < JTEXT_MAX_DEPTH + 5; i++) {
        json_t *next = json_array();
        json_array_append_new(cur, next);
        cur = next;
    }
    CHECK(jtext_dumps(deep, NULL) == NULL);
    json_decref(deep);
    json_decref(doc);
}

TEST(render_prediction_reply_is_the_jansson_document)
{
    enum { N = 5 };
    double t[N] = {-1, 0, 0.25, 2, 3}, y[4 * N];
    unsigned char flags[N] = {1, 0, 0, 0, 1};
    for (size_t i = 0; i < 4 * N; i++) y[i] = 0.1 * (double)i - 0.7;
    y[7] = NAN;
    render_prediction_extra x = {{0, 2}, 1, flags};
    size_t len = 0, nonfinite = 0;
    char *ours = render_prediction_reply("mdl_0123abcd", t, y, N, &x, &len, &nonfinite);
    CHECK(ours && nonfinite == 1 && len == strlen(ours));
    json_t *want = jansson_prediction("mdl_0123abcd", t, y, N);
    json_object_set_new(want, "span", json_pack("[f, f]", 0.0, 2.0));
    json_object_set_new(want, "partial", json_true());
    json_t *fl = json_array();
    for (int k = 0; k < N; k++) json_array_append_new(fl, json_boolean(flags[k]));
    json_object_set_new(want, "extrapolated", fl);
    char *via_tree = jtext_dumps(want, NULL);
    CHECK_MSG(via_tree && strcmp(ours, via_tree) == 0, "%s\n%s", ours, via_tree ? via_tree : "");
    free(via_tree);
    free(ours);
    /* without flags: no "extrapolated", partial false */
    x.extrapolated = NULL;
    x.partial = 0;
    ours = render_prediction_reply("mdl_0123abcd", t, y, N, &x, &len, &nonfinite);
    json_object_del(want, "extrapolated");
    json_object_set_new(want, "partial", json_false());
    via_tree = jtext_dumps(want, NULL);
    CHECK(ours && via_tree && strcmp(ours, via_tree) == 0);
    free(via_tree);
    free(ours);
    json_decref(want);
}

TEST(render_prediction_csv_cells)
{
    double t[2] = {0.1, 0.3}, y[8] = {0.29999999999999999, 1, 2, 3, NAN, 5, 6, 7};
    unsigned char flags[2] = {0, 1};
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    CHECK(f && render_prediction_csv(t, y, 2, flags, f) == 0 && fclose(f) == 0);
    CHECK_MSG(
        !strcmp(
            buf,
            "t,x,theta,v,omega,extrapolated\n0.1,0.3,2.0,,6.0,false\n0.3,1.0,3.0,5.0,7.0,true\n"),
        "%s", buf);
    free(buf);
}
