/*
** pinn.h: the physics-informed neural network trainer for the pendulum
** (the umbrella header: server/, client/ and tests include this one).
**
** Given a reference trajectory (the RK45 run of a simulation spec) and a
** training configuration, pinn_train fits networks N(tau) whose output is
** the z-scored state, with the loss of docs/MODEL.md. The parts:
**
**   pinn_config.h  the hyper-parameters (presets, validation), the
**                  reference data, the hashes a checkpoint is tied to
**   pinn_norm.h    normalisation: tau from t, y from yhat, dy/dt from
**                  dyhat/dtau, the time features, the hard-IC transform
**   pinn_loss.h    L_data, L_physics, L_ic, their weighted total and its
**                  gradient (pinn_batch, pinn_loss_eval)
**   pinn_model.h   trained models: prediction, metrics
**   pinn_train.h   pinn_train with its hooks and report, and
**                  pinn_checkpoint_model
**
** and, inside the trainer, pinn_wtrain.h (one window's training: phases,
** epochs) and pinn_ckpt.h (the checkpoint bytes).
**
** Phases, in order, for each time window: "pretrain" (AdamW on L_data),
** "physics" (AdamW on the total, collocation resampled every epoch,
** stratified-random), "lbfgs" (full-batch L-BFGS with strong-Wolfe line
** search on the total, fixed collocation). Options: time features (sin/cos
** of t at the linearised normal-mode frequencies and harmonics as extra
** inputs), a hard initial condition (yhat = yhat0 + (tau - tau0) N(tau),
** which removes L_ic), per-component residual scaling, gradient-norm
** balancing of lambda_physics, and time windows (a network per window, each
** anchored at the reference state at its left end; prediction picks the
** window).
**
** Pure computation: no I/O, no threads (the caller sets the BLAS thread
** count), no clocks except for the phase timings in pinn_report. Hooks give
** progress, checkpoints (a byte buffer) and cancellation. The same data,
** config and seed (and BLAS thread count) give bit-identical models, and a
** run resumed from a checkpoint continues bit-identically, as far as the
** BLAS is deterministic. OpenBLAS 0.3.21's dasum is not quite: its last
** bit depends on the address of its vector modulo 32, and lbfgs.c takes
** the first step length of an L-BFGS phase from it, so where malloc put
** that buffer can change an L-BFGS result.
*/
#ifndef PINN_H
#define PINN_H

#include "pinn_config.h"
#include "pinn_loss.h"
#include "pinn_model.h"
#include "pinn_norm.h"
#include "pinn_train.h"

#endif
