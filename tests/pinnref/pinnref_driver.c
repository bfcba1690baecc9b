/*
** pinnref_driver.c: evaluates the PINN losses and gradients of a network +
** batch given as JSON in the input format of tests/ref/pinn_torch_ref.py,
** through the real core code (pinn_loss_eval), and prints the output in
** that script's format (loss_data, loss_physics, loss_ic, loss_total,
** grad_W, grad_b), so that tests/pinnref/run.sh can compare the two.
**
** usage: pinnref_driver CASE.json > OUT.json
*/
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pinn.h"

static double num(json_t *o, const char *k)
{
    return json_number_value(json_object_get(o, k));
}

/* Copy a JSON array of numbers into a new array; *n gets the length. */
static double *nums(json_t *a, size_t *n)
{
    size_t len = json_array_size(a);
    double *v = malloc((len ? len : 1) * sizeof *v);
    if (!v) return NULL;
    for (size_t i = 0; i < len; i++) v[i] = json_number_value(json_array_get(a, i));
    *n = len;
    return v;
}

static json_t *arr(const double *v, size_t n)
{
    json_t *a = json_array();
    for (size_t i = 0; i < n; i++) json_array_append_new(a, json_real(v[i]));
    return a;
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: pinnref_driver CASE.json\n");
        return 2;
    }
    json_error_t jerr;
    json_t *c = json_load_file(argv[1], 0, &jerr);
    if (!c) {
        fprintf(stderr, "pinnref_driver: %s: %s\n", argv[1], jerr.text);
        return 1;
    }
    json_t *layers = json_object_get(c, "layers");
    int nl = (int)json_array_size(layers) - 1, sizes[MLP_MAX_LAYERS + 1];
    if (nl < 1 || nl > MLP_MAX_LAYERS) return 1;
    for (int l = 0; l <= nl; l++) sizes[l] = (int)json_integer_value(json_array_get(layers, (size_t)l));
    mlp net;
    if (mlp_init(&net, nl, sizes) != 0) return 1;
    for (int l = 0; l < nl; l++) {
        json_t *W = json_array_get(json_object_get(c, "W"), (size_t)l);
        json_t *b = json_array_get(json_object_get(c, "b"), (size_t)l);
        double *w = net.params + mlp_weight_offset(&net, l), *bb = net.params + mlp_bias_offset(&net, l);
        for (size_t i = 0; i < json_array_size(W); i++) w[i] = json_number_value(json_array_get(W, i));
        for (size_t i = 0; i < json_array_size(b); i++) bb[i] = json_number_value(json_array_get(b, i));
    }
    pendulum_params p;
    pendulum_params_default(&p);
    json_t *jp = json_object_get(c, "params");
    for (int i = 0; i < 10; i++) *pendulum_param_ref(&p, i) = num(jp, pendulum_param_names[i]);
    pinn_batch b;
    memset(&b, 0, sizeof b);
    b.params = &p;
    b.mu_t = num(c, "mu_t");
    b.s_t = num(c, "s_t");
    for (int i = 0; i < 4; i++) {
        b.mu_y[i] = json_number_value(json_array_get(json_object_get(c, "mu_y"), (size_t)i));
        b.s_y[i] = json_number_value(json_array_get(json_object_get(c, "s_y"), (size_t)i));
        b.y0[i] = json_number_value(json_array_get(json_object_get(c, "y0"), (size_t)i));
    }
    b.t0 = num(c, "t0");
    size_t nd = 0, nc = 0, k;
    double *td = nums(json_object_get(c, "t_data"), &nd);
    double *tc = nums(json_object_get(c, "t_colloc"), &nc);
    double *yd = malloc((4 * nd + 1) * sizeof *yd);
    if (!td || !tc || !yd) return 1;
    for (int i = 0; i < 4; i++) {
        json_t *col = json_array_get(json_object_get(c, "y_data"), (size_t)i);
        for (k = 0; k < nd; k++) yd[(size_t)i * nd + k] = json_number_value(json_array_get(col, k));
    }
    b.n_data = nd;
    b.t_data = td;
    b.y_data = yd;
    b.n_colloc = nc;
    b.t_colloc = tc;
    b.lambda_data = num(c, "lambda_data");
    b.lambda_physics = num(c, "lambda_physics");
    b.lambda_ic = num(c, "lambda_ic");
    double *g = calloc(net.n_params, sizeof *g);
    pinn_losses L;
    if (!g || pinn_loss_eval(&net, &b, &L, g) != 0) {
        fprintf(stderr, "pinnref_driver: evaluation failed\n");
        return 1;
    }
    json_t *out = json_object(), *gW = json_array(), *gb = json_array();
    json_object_set_new(out, "loss_data", json_real(L.data));
    json_object_set_new(out, "loss_physics", json_real(L.physics));
    json_object_set_new(out, "loss_ic", json_real(L.ic));
    json_object_set_new(out, "loss_total", json_real(L.total));
    for (int l = 0; l < nl; l++) {
        json_array_append_new(gW, arr(g + mlp_weight_offset(&net, l), (size_t)sizes[l + 1] * (size_t)sizes[l]));
        json_array_append_new(gb, arr(g + mlp_bias_offset(&net, l), (size_t)sizes[l + 1]));
    }
    json_object_set_new(out, "grad_W", gW);
    json_object_set_new(out, "grad_b", gb);
    char *s = json_dumps(out, JSON_REAL_PRECISION(17) | JSON_COMPACT);
    if (!s) return 1;
    puts(s);
    free(s);
    json_decref(out);
    json_decref(c);
    free(g);
    free(td);
    free(tc);
    free(yd);
    mlp_free(&net);
    return 0;
}
