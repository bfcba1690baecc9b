/*
** http.c (fuzz): what the HTTP layer parses itself, without a daemon.
**
** server/http.c is included, so its static helpers are reachable: the
** route matcher (on the daemon's route shapes), the Content-Type check,
** the bearer-token comparison and --listen parsing; then the query
** parameters through their spec_parse_* parsers. The input is up to
** thirteen '\n'-separated fields (a lone "-" is an absent value): path,
** Content-Type, token, listen, limit, cursor, format, fields, Accept,
** flag, status, name, n_points.
*/
#include <assert.h>

#include "../../server/http.c"
#include "fuzz.h"

static const char *const fuzz_patterns[] = {
    "/healthz", "/", "/dashboard/{file}", "/v1/simulations", "/v1/simulations/{id}",
    "/v1/models/{id}/predict", "/v2", "/v2/models/{name}/infer", "/{a}/{b}", "/{a}/{b}/{c}",
};

static void fuzz_routes(const char *path)
{
    for (size_t i = 0; i < sizeof fuzz_patterns / sizeof *fuzz_patterns; i++) {
        char params[HTTP_MAX_PARAMS][HTTP_PARAM_MAX];
        if (http_match(fuzz_patterns[i], path, params))
            assert(http_match(fuzz_patterns[i], path, NULL));
    }
    (void)http_is_oip(path);
}

static void fuzz_query(const uint8_t *data, size_t size)
{
    char *f[9];
    for (int i = 0; i < 9; i++) f[i] = fuzz_field(data, size, 4 + i);
    spec_errors err = {0};
    spec_limits lim;
    int limit, flag;
    long long before;
    spec_view view;
    const char *status;
    char name[SPEC_NAME_MAX + 1];
    size_t n = 100;
    spec_limits_default(&lim);
    spec_parse_page(f[0], f[1], &limit, &before, &err);
    spec_parse_sim_view(f[2], f[3], f[4], &view, &err);
    spec_parse_flag("cascade", f[5], &flag, &err);
    spec_parse_model_status(f[6], &status, &err);
    spec_parse_model_name(f[7], name, &err);
    spec_parse_compare(f[8], &lim, &n, &err);
    assert(err.n <= SPEC_MAX_ERRORS);
    char buf[256], cursor[32];
    spec_errors_format(&err, buf, sizeof buf);
    spec_format_cursor(before, cursor, sizeof cursor);
    for (int i = 0; i < 9; i++) free(f[i]);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *path = fuzz_field(data, size, 0), *ct = fuzz_field(data, size, 1);
    char *token = fuzz_field(data, size, 2), *listen = fuzz_field(data, size, 3);
    if (path) fuzz_routes(path);
    (void)http_media_type_is(ct, "application/json");
    if (token) assert(http_token_equal(token, token));
    if (token && path) (void)http_token_equal(token, path);
    if (listen) {
        char host[128];
        int port = -1;
        if (http_parse_listen(listen, host, sizeof host, &port) == 0)
            assert(port >= 0 && port <= 65535 && strlen(host) < sizeof host);
    }
    fuzz_query(data, size);
    free(path);
    free(ct);
    free(token);
    free(listen);
    return 0;
}
