/*
** pendulum.c: equations of motion, Jacobian, energy and normal modes of the
** dual-spring pendulum. The derivation (Euler-Lagrange with generalized
** forces for damping and forcing) is in docs/MODEL.md; the code follows it
** term by term so that the two can be read side by side.
*/
#include "pendulum.h"

#include <math.h>
#include <stddef.h>

const char *const pendulum_state_names[PENDULUM_DIM] = {"x", "theta", "v", "omega"};
const char *const pendulum_param_names[10] = {"M", "m",   "l",       "k1", "k2",
                                              "g", "c_x", "c_theta", "F0", "Omega"};

void pendulum_params_default(pendulum_params *p)
{
    p->M = 1.0;
    p->m = 0.5;
    p->l = 1.0;
    p->k1 = 5.0;
    p->k2 = 5.0;
    p->g = 9.81;
    p->c_x = 0.0;
    p->c_theta = 0.0;
    p->F0 = 0.0;
    p->Omega = 0.0;
}

double *pendulum_param_ref(pendulum_params *p, int i)
{
    double *fields[10] = {&p->M, &p->m,   &p->l,       &p->k1, &p->k2,
                          &p->g, &p->c_x, &p->c_theta, &p->F0, &p->Omega};
    return (i >= 0 && i < 10) ? fields[i] : NULL;
}

const char *pendulum_params_validate(const pendulum_params *p, const char **why)
{
    /* 0: must be > 0, 1: must be >= 0, 2: any finite value */
    static const int rule[10] = {0, 0, 0, 1, 1, 1, 1, 1, 2, 1};
    static const char *const text[3] = {"must be a finite number greater than 0",
                                        "must be a finite number greater than or equal to 0",
                                        "must be a finite number"};
    pendulum_params q = *p;
    for (int i = 0; i < 10; i++) {
        double v = *pendulum_param_ref(&q, i);
        int bad = !isfinite(v) || (rule[i] == 0 && !(v > 0)) || (rule[i] == 1 && !(v >= 0));
        if (bad) {
            if (why) *why = text[rule[i]];
            return pendulum_param_names[i];
        }
    }
    return NULL;
}

/* The generalized forces R1, R2 of model.md and the mass-matrix determinant
** D / l; shared by the right-hand side and the Jacobian. Inline: the
** right-hand side is the solver's inner loop, and a call returning the
** struct through memory costs about as much as the arithmetic. The
** damping and forcing terms are skipped when their coefficient is zero:
** they would add an exact zero (the values are the same; at most the sign
** of a zero result differs), and the c_theta term costs a division. */
typedef struct {
    double s, c, D, R1, R2;
} pendulum_terms;

static inline pendulum_terms pendulum_eval_terms(const pendulum_params *p, double t,
                                                 const double *y)
{
    pendulum_terms k;
    double K = p->k1 + p->k2;
    k.s = sin(y[PENDULUM_THETA]);
    k.c = cos(y[PENDULUM_THETA]);
    k.D = p->M + p->m * k.s * k.s;
    k.R1 = p->m * p->l * y[PENDULUM_OMEGA] * y[PENDULUM_OMEGA] * k.s - K * y[PENDULUM_X];
    if (p->F0 != 0.0) k.R1 += p->F0 * cos(p->Omega * t);
    if (p->c_x != 0.0) k.R1 -= p->c_x * y[PENDULUM_V];
    k.R2 = -p->g * k.s;
    if (p->c_theta != 0.0) k.R2 -= p->c_theta * y[PENDULUM_OMEGA] / (p->m * p->l);
    return k;
}

void pendulum_rhs(const pendulum_params *p, double t, const double *y, double *dydt)
{
    pendulum_terms k = pendulum_eval_terms(p, t, y);
    dydt[PENDULUM_X] = y[PENDULUM_V];
    dydt[PENDULUM_THETA] = y[PENDULUM_OMEGA];
    dydt[PENDULUM_V] = (k.R1 - p->m * k.c * k.R2) / k.D;
    dydt[PENDULUM_OMEGA] = ((p->M + p->m) * k.R2 - k.c * k.R1) / (p->l * k.D);
}

void pendulum_jacobian(const pendulum_params *p, double t, const double *y, double *J)
{
    pendulum_terms k = pendulum_eval_terms(p, t, y);
    double K = p->k1 + p->k2, m = p->m, l = p->l, w = y[PENDULUM_OMEGA];
    /* Partial derivatives of R1, R2 and D with respect to [x, theta, v, omega]. */
    double dR1[4] = {-K, m * l * w * w * k.c, -p->c_x, 2.0 * m * l * w * k.s};
    double dR2[4] = {0.0, -p->g * k.c, 0.0, -p->c_theta / (m * l)};
    double dD[4] = {0.0, 2.0 * m * k.s * k.c, 0.0, 0.0};
    double dc[4] = {0.0, -k.s, 0.0, 0.0};
    double na = k.R1 - m * k.c * k.R2;          /* numerator of x'' */
    double nb = (p->M + m) * k.R2 - k.c * k.R1; /* numerator of l theta'' */
    for (int j = 0; j < 4; j++) {
        double dna = dR1[j] - m * (dc[j] * k.R2 + k.c * dR2[j]);
        double dnb = (p->M + m) * dR2[j] - (dc[j] * k.R1 + k.c * dR1[j]);
        J[0 * 4 + j] = (j == PENDULUM_V);
        J[1 * 4 + j] = (j == PENDULUM_OMEGA);
        J[2 * 4 + j] = (dna * k.D - na * dD[j]) / (k.D * k.D);
        J[3 * 4 + j] = (dnb * k.D - nb * dD[j]) / (l * k.D * k.D);
    }
}

double pendulum_energy(const pendulum_params *p, const double *y)
{
    double x = y[PENDULUM_X], th = y[PENDULUM_THETA], v = y[PENDULUM_V], w = y[PENDULUM_OMEGA];
    double kinetic = 0.5 * (p->M + p->m) * v * v + p->m * p->l * v * w * cos(th) +
                     0.5 * p->m * p->l * p->l * w * w;
    double potential = 0.5 * (p->k1 + p->k2) * x * x - p->m * p->g * p->l * cos(th);
    return kinetic + potential;
}

void pendulum_normal_modes(const pendulum_params *p, double w[2])
{
    /* det(Kmat - w^2 Mmat) = 0 with Mmat = [[M+m, m l], [1, l]] and
    ** Kmat = diag(K, g): a quadratic in lambda = w^2,
    ** (M l) lambda^2 - (K l + (M+m) g) lambda + K g = 0. */
    double K = p->k1 + p->k2;
    double a = p->M * p->l, b = -(K * p->l + (p->M + p->m) * p->g), c = K * p->g;
    double disc = sqrt(fmax(b * b - 4.0 * a * c, 0.0));
    /* The numerically stable pair of roots. */
    double q = -0.5 * (b - disc);
    double l1 = q != 0.0 ? c / q : 0.0, l2 = q / a;
    double lo = fmin(l1, l2), hi = fmax(l1, l2);
    w[0] = sqrt(fmax(lo, 0.0));
    w[1] = sqrt(fmax(hi, 0.0));
}

/* Partial derivatives of R1, R2 and D with respect to the 10 parameters
** (model.md): the building blocks of pendulum_param_jacobian. */
static void pendulum_param_partials(const pendulum_params *p, const pendulum_terms *k, double t,
                                    const double *y, double dR1[10], double dR2[10], double dD[10])
{
    double m = p->m, l = p->l, w = y[PENDULUM_OMEGA], x = y[PENDULUM_X];
    double ml = m * l, wt = p->Omega * t;
    for (int j = 0; j < 10; j++) dR1[j] = dR2[j] = dD[j] = 0.0;
    dR1[1] = l * w * w * k->s; /* m */
    dR1[2] = m * w * w * k->s; /* l */
    dR1[3] = dR1[4] = -x;      /* k1, k2 */
    dR1[6] = -y[PENDULUM_V];   /* c_x */
    dR1[8] = cos(wt);          /* F0 */
    dR1[9] = -p->F0 * t * sin(wt);
    dR2[1] = p->c_theta * w / (ml * m); /* m */
    dR2[2] = p->c_theta * w / (ml * l); /* l */
    dR2[5] = -k->s;                     /* g */
    dR2[7] = -w / ml;                   /* c_theta */
    dD[0] = 1.0;                        /* M */
    dD[1] = k->s * k->s;                /* m */
}

void pendulum_param_jacobian(const pendulum_params *p, double t, const double *y, double *Jp)
{
    pendulum_terms k = pendulum_eval_terms(p, t, y);
    double dR1[10], dR2[10], dD[10];
    pendulum_param_partials(p, &k, t, y, dR1, dR2, dD);
    double Mm = p->M + p->m, l = p->l;
    double na = k.R1 - p->m * k.c * k.R2; /* numerator of x'' */
    double nb = Mm * k.R2 - k.c * k.R1;   /* numerator of l theta'' */
    for (int j = 0; j < 10; j++) {
        double dm = (j == 1), dMm = (j == 0 || j == 1);
        double dna = dR1[j] - dm * k.c * k.R2 - p->m * k.c * dR2[j];
        double dnb = dMm * k.R2 + Mm * dR2[j] - k.c * dR1[j];
        Jp[0 * 10 + j] = 0.0;
        Jp[1 * 10 + j] = 0.0;
        Jp[2 * 10 + j] = (dna * k.D - na * dD[j]) / (k.D * k.D);
        Jp[3 * 10 + j] = (dnb * k.D - nb * dD[j]) / (l * k.D * k.D);
        if (j == 2) Jp[3 * 10 + j] -= nb / (l * l * k.D); /* the 1/l factor itself */
    }
}
