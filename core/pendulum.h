/*
** pendulum.h: the dual-spring pendulum, the one definition of its physics.
**
** A block of mass M on a frictionless track, tied to the walls by two
** horizontal springs (k1, k2), carries a pendulum of length l and bob mass m.
** State y = [x, theta, v, omega] (metres, radians, m/s, rad/s). Optional
** viscous damping on the block (c_x) and at the pivot (c_theta) and a
** horizontal force F0 cos(Omega t) on the block, all zero by default.
**
** Everything that needs the equations of motion (the RK solver, the PINN
** residual and its gradient, the energy checks) calls this module, so the
** physics exists exactly once in the code base. Pure computation: no I/O,
** no allocation.
*/
#ifndef PENDULUM_H
#define PENDULUM_H

enum { PENDULUM_X = 0, PENDULUM_THETA = 1, PENDULUM_V = 2, PENDULUM_OMEGA = 3, PENDULUM_DIM = 4 };

typedef struct pendulum_params {
    double M;       /* block mass [kg], > 0 */
    double m;       /* bob mass [kg], > 0 */
    double l;       /* pendulum length [m], > 0 */
    double k1, k2;  /* spring stiffnesses [N/m], >= 0 */
    double g;       /* gravity [m/s^2], >= 0 */
    double c_x;     /* block damping [N s/m], >= 0 */
    double c_theta; /* pivot damping [N m s/rad], >= 0 */
    double F0;      /* forcing amplitude [N], any finite value */
    double Omega;   /* forcing angular frequency [rad/s], >= 0 */
} pendulum_params;

/* Names of the state components and of the parameters, in struct order. */
extern const char *const pendulum_state_names[PENDULUM_DIM];
extern const char *const pendulum_param_names[10];

/* Fill *p with the standard parameter set (M=1, m=0.5, l=1, k1=k2=5,
** g=9.81, no damping, no forcing). */
void pendulum_params_default(pendulum_params *p);

/* Pointer to the i-th parameter (0..9, in pendulum_param_names order), so
** that parsers and printers can walk the struct by name. */
double *pendulum_param_ref(pendulum_params *p, int i);

/* Check that every parameter is finite and in range. Returns NULL when *p is
** valid, else the name of the first bad parameter and sets *why (if not
** NULL) to a static description of the constraint. */
const char *pendulum_params_validate(const pendulum_params *p, const char **why);

/* The right-hand side dy/dt = f(t, y). y and dydt are arrays of 4 and may
** not alias. */
void pendulum_rhs(const pendulum_params *p, double t, const double *y, double *dydt);

/* Jacobian J[i][j] = d f_i / d y_j at (t, y), row-major 4x4. Used by the
** PINN's physics-loss gradient. */
void pendulum_jacobian(const pendulum_params *p, double t, const double *y, double *J);

/* Parameter Jacobian Jp[i][j] = d f_i / d p_j at (t, y), row-major 4x10,
** parameters in pendulum_param_names order (M, m, l, k1, k2, g, c_x,
** c_theta, F0, Omega). Rows 0 and 1 (dx/dt = v, dtheta/dt = omega) are
** zero. Feeds the forward sensitivities of core/sens.h. y is an array of 4,
** Jp of 40; no aliasing. */
void pendulum_param_jacobian(const pendulum_params *p, double t, const double *y, double *Jp);

/* Total mechanical energy (kinetic + spring + gravity) of state y. */
double pendulum_energy(const pendulum_params *p, const double *y);

/* The two normal-mode angular frequencies of the undamped system linearised
** about x = theta = 0, ascending (w[0] <= w[1]). A zero stiffness gives a
** zero frequency. */
void pendulum_normal_modes(const pendulum_params *p, double w[2]);

#endif
