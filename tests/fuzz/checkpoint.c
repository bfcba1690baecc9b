/*
** checkpoint.c (fuzz): training checkpoints (`pendulumd train --resume`,
** and the checkpoints the daemon resumes jobs from).
**
** At start-up a tiny training run (11 samples, a 1 x 3 network, two
** windows, a few epochs of each phase) records its checkpoints; the first
** becomes the template. A checkpoint is tied to its data and config by
** two hashes and guarded by a CRC-32, so the input is the state that
** follows the hashes: it is wrapped in the template's magic, version and
** hashes and a correct CRC here. The first byte picks the consumer: even
** pinn_checkpoint_model (the preview), odd pinn_train (a full resume of
** the tiny run).
*/
#include <assert.h>
#include <stdio.h>

#include "fuzz.h"
#include "model_io.h"
#include "pinn.h"
#include "sim.h"

#define FUZZ_CKPT_PREFIX (8 + 4 + 8 + 8) /* magic, version, config and data hashes */

static sim_result fuzz_ref;
static pinn_data fuzz_data;
static pinn_config fuzz_cfg;
static unsigned char fuzz_prefix[FUZZ_CKPT_PREFIX];

/* FUZZ_CKPT_SEEDS=DIR: write every checkpoint's state (without prefix and
** CRC) to DIR as a seed. */
static int fuzz_on_ckpt(const unsigned char *state, size_t len, const pinn_progress *p, void *ctx)
{
    int *n = ctx;
    const char *dir = getenv("FUZZ_CKPT_SEEDS");
    (void)p;
    if (len < FUZZ_CKPT_PREFIX + 4) abort();
    if ((*n)++ == 0) memcpy(fuzz_prefix, state, FUZZ_CKPT_PREFIX);
    if (dir) {
        char path[512];
        snprintf(path, sizeof path, "%s/ckpt-%02d-%s-w%d-e%ld", dir, *n, pinn_phase_name(p->phase),
                 p->window, p->epoch);
        FILE *f = fopen(path, "wb");
        unsigned char mode = (unsigned char)(*n & 1);
        if (!f || fwrite(&mode, 1, 1, f) != 1 ||
            fwrite(state + FUZZ_CKPT_PREFIX, 1, len - FUZZ_CKPT_PREFIX - 4, f) !=
                len - FUZZ_CKPT_PREFIX - 4 || fclose(f))
            abort();
    }
    return 0;
}

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    sim_spec s;
    (void)argc, (void)argv;
    sim_spec_default(&s);
    s.t1 = 1.0;
    s.n_points = 11;
    s.y0[0] = 0.1;
    s.y0[1] = 0.3;
    if (sim_run(&s, &fuzz_ref) != 0 || fuzz_ref.status != ODE_SUCCESS) abort();
    fuzz_data.params = s.params;
    fuzz_data.t0 = s.t0;
    fuzz_data.t1 = s.t1;
    memcpy(fuzz_data.y0, s.y0, sizeof s.y0);
    fuzz_data.n = fuzz_ref.n;
    fuzz_data.t = fuzz_ref.t;
    fuzz_data.y = fuzz_ref.y;
    sim_spec_free(&s);
    if (pinn_config_preset("accurate", &fuzz_cfg)) abort();
    fuzz_cfg.hidden_layers = 1;
    fuzz_cfg.width = 3;
    fuzz_cfg.time_features = 1;
    fuzz_cfg.pretrain_epochs = 2;
    fuzz_cfg.physics_epochs = 2;
    fuzz_cfg.lbfgs_iterations = 2;
    fuzz_cfg.n_collocation = 4;
    fuzz_cfg.windows = 2;
    fuzz_cfg.lbfgs_history = 2;
    fuzz_cfg.progress_every = 0;
    fuzz_cfg.checkpoint_every = 1;
    fuzz_cfg.seed = 7;
    int n = 0;
    pinn_hooks hk = {.checkpoint = fuzz_on_ckpt, .checkpoint_ctx = &n};
    pinn_model *m = NULL;
    char err[256];
    if (pinn_train(&fuzz_data, &fuzz_cfg, &hk, NULL, 0, &m, NULL, err, sizeof err) != PINN_OK ||
        n == 0) {
        fprintf(stderr, "fuzz checkpoint: the template run failed: %s\n", err);
        abort();
    }
    pinn_model_free(m);
    fuzz_cfg.checkpoint_every = 0;
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1) return 0;
    size_t state = size - 1, len = FUZZ_CKPT_PREFIX + state + 4;
    unsigned char *buf = malloc(len);
    if (!buf) abort();
    memcpy(buf, fuzz_prefix, FUZZ_CKPT_PREFIX);
    memcpy(buf + FUZZ_CKPT_PREFIX, data + 1, state);
    uint32_t crc = model_crc32(0, buf, len - 4);
    for (int i = 0; i < 4; i++) buf[len - 4 + i] = (unsigned char)(crc >> (8 * i));
    pinn_model *m = NULL;
    char err[256];
    pinn_status st;
    if (data[0] & 1)
        st = pinn_train(&fuzz_data, &fuzz_cfg, NULL, buf, len, &m, NULL, err, sizeof err);
    else
        st = pinn_checkpoint_model(&fuzz_data, &fuzz_cfg, buf, len, &m, err, sizeof err);
    assert((st == PINN_OK) == (m != NULL));
    if (m) {
        double t[2] = {0.0, 1.0}, y[8];
        assert(pinn_predict(m, t, 2, y, NULL) == 0);
    }
    pinn_model_free(m);
    free(buf);
    return 0;
}
