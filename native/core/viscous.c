/* The Kelvin-Voigt wall (docs/method.md, "Viscoelastic wall").
 *
 * P = P_e(A) + (Gamma / (A0 sqrt(A))) dA/dt adds to the momentum equation the diffusion
 *     dQ/dt = (A / rho) d/dx( nu(A) dQ/dx ) =: L(A) Q,   nu = Gamma / (A0 sqrt(A)),
 * treated implicitly: Crank-Nicolson halves around the Hancock step (Strang), or the
 * Crank-Nicolson/Adams-Bashforth pair with AB2.  Each implicit part is one tridiagonal
 * solve along the vessel (Thomas), nu at the current areas; only Q changes, so mass stays
 * exact.  At an end the neighbour is the boundary state half a cell away (Dirichlet). */
#include "internal.h"

/* Does any vessel's wall have the viscous term `term` (VISC_KELVIN_VOIGT, VISC_OPENBF)? */
int has_viscous_wall(const hemo_sim *s, double term) {
    const hemo_arrays *a = &s->a;
    for (int64_t v = 0; v < a->n_vessels; v++)
        if (ROW(a->cp, C_VISC, a->n_cells)[a->vstart[v]] == term) return 1;
    return 0;
}

/* nu = Gamma / (A0 sqrt(A)) at a face, from nu0 = Gamma / A0 there and the face area */
static inline double face_viscosity(double nu0, double area) { return nu0 / sqrt(area); }

static inline int viscous(const hemo_sim *s, int64_t v) {
    return ROW(s->a.cp, C_VISC, s->a.n_cells)[s->a.vstart[v]] == VISC_KELVIN_VOIGT;
}

/* the Thomas algorithm's back substitution Q[i] = d[i] - c[i] Q[i+1] over one vessel */
static inline void back_substitute(double *Q, const double *c, const double *d, int64_t st,
                                   int64_t n) {
    double q_next = d[st + n - 1];
    Q[st + n - 1] = q_next;
    for (int64_t j = n - 2; j >= 0; j--) {
        int64_t i = st + j;
        q_next = d[i] - c[i] * q_next;
        Q[i] = q_next;
    }
}

/* What a pass over vessel v needs: its cells, faces and ends, k = h / (rho dz^2) and the
 * faces' Gamma / A0 */
typedef struct visc_span {
    int64_t st, n, f0, e0;
    double k;
    const double *nu0;
} visc_span;

static inline visc_span visc_span_of(const hemo_sim *s, int64_t v, double h) {
    const hemo_arrays *a = &s->a;
    visc_span p;
    p.st = a->vstart[v];
    p.n = a->vn[v];
    p.f0 = p.st + v;
    p.e0 = 2 * v;
    double dz = ROW(a->cp, C_DZ, a->n_cells)[p.st];
    p.k = h / (s->rho * dz * dz);
    p.nu0 = ROW(a->fp, F_VISC, a->n_faces);
    return p;
}

/* nu at the right face of cell j: the mean area of its two cells inside, the boundary
 * state half a cell away at the distal end (the gradient over dz/2: twice nu) */
static inline double right_nu(const hemo_sim *s, const visc_span *p, int64_t j) {
    const double *A = s->a.A;
    int64_t i = p->st + j;
    if (j == p->n - 1) return 2.0 * face_viscosity(p->nu0[p->f0 + p->n], s->a.UbA[p->e0 + 1]);
    return face_viscosity(p->nu0[p->f0 + j + 1], 0.5 * (A[i] + A[i + 1]));
}

/* nu at the proximal end's face (twice nu: the boundary state half a cell away) */
static inline double left_nu(const hemo_sim *s, const visc_span *p) {
    return 2.0 * face_viscosity(p->nu0[p->f0], s->a.UbA[p->e0]);
}

/* One row of the Thomas algorithm's forward sweep for (I - h L): diagonal
 * 1 + r (nu_m + nu_p), off-diagonals -r nu_m (none in the first row), -r nu_p (none in the
 * last); c'_i, d'_i from the previous row's */
static inline void thomas_row(const visc_span *p, int64_t j, double r, double nu_m,
                              double nu_p, double rhs, double *c_prev, double *d_prev) {
    double upper = j == p->n - 1 ? 0.0 : -r * nu_p;
    double lower = j == 0 ? 0.0 : -r * nu_m;
    double inv = 1.0 / (1.0 + r * (nu_m + nu_p) - lower * *c_prev);
    *c_prev = upper * inv;
    *d_prev = (rhs - lower * *d_prev) * inv;
}

/* out_i += h (L Q)_i in vessel v (the explicit half) */
static void viscous_apply(hemo_sim *s, int64_t v, double h, double *out) {
    visc_span p = visc_span_of(s, v, h);
    const double *A = s->a.A, *Q = s->a.Q;
    double nu_m = left_nu(s, &p);
    double q_left = s->a.UbQ[p.e0];
    for (int64_t j = 0; j < p.n; j++) {
        int64_t i = p.st + j;
        double nu_p = right_nu(s, &p, j);
        double q_right = j == p.n - 1 ? s->a.UbQ[p.e0 + 1] : Q[i + 1];
        double q = Q[i];
        out[i] += p.k * A[i] * (nu_p * (q_right - q) - nu_m * (q - q_left));
        nu_m = nu_p;
        q_left = q;
    }
}

/* Q <- (I - h L)^{-1} (Q + rhs_add) in vessel v, the ends' flows UbQ (Dirichlet); the
 * forward sweep leaves c'_i in cw and d'_i in rhs_add (the matrix is strictly diagonally
 * dominant: no pivoting). */
static void viscous_solve(hemo_sim *s, int64_t v, double h, double *rhs_add, double *cw) {
    visc_span p = visc_span_of(s, v, h);
    const double *A = s->a.A, *UbQ = s->a.UbQ;
    double nu_m = left_nu(s, &p);
    double c_prev = 0.0, d_prev = 0.0;
    for (int64_t j = 0; j < p.n; j++) {
        int64_t i = p.st + j;
        double r = p.k * A[i];
        double rhs = s->a.Q[i] + rhs_add[i];
        double nu_p = right_nu(s, &p, j);
        if (j == 0) rhs += r * nu_m * UbQ[p.e0];
        if (j == p.n - 1) rhs += r * nu_p * UbQ[p.e0 + 1];
        thomas_row(&p, j, r, nu_m, nu_p, rhs, &c_prev, &d_prev);
        cw[i] = c_prev;
        rhs_add[i] = d_prev;
        nu_m = nu_p;
    }
    back_substitute(s->a.Q, cw, rhs_add, p.st, p.n);
}

/* Q <- (I - h L)^{-1} (I + h L) Q in vessel v in one pass (each face's nu once), the ends'
 * flows qb_exp in the explicit half and qb_imp in the implicit one */
static void viscous_cn_vessel(hemo_sim *s, int64_t v, const double *qb_exp,
                              const double *qb_imp, double h, double *cw, double *dw) {
    visc_span p = visc_span_of(s, v, h);
    const double *A = s->a.A;
    double *Q = s->a.Q;
    double nu_m = left_nu(s, &p);
    double q_left = qb_exp[p.e0];
    double c_prev = 0.0, d_prev = 0.0;
    for (int64_t j = 0; j < p.n; j++) {
        int64_t i = p.st + j;
        double r = p.k * A[i];
        double q = Q[i];
        double nu_p = right_nu(s, &p, j);
        double q_right = j == p.n - 1 ? qb_exp[p.e0 + 1] : Q[i + 1];
        double rhs = q + r * (nu_p * (q_right - q) - nu_m * (q - q_left));
        if (j == 0) rhs += r * nu_m * qb_imp[p.e0];
        if (j == p.n - 1) rhs += r * nu_p * qb_imp[p.e0 + 1];
        thomas_row(&p, j, r, nu_m, nu_p, rhs, &c_prev, &d_prev);
        cw[i] = c_prev;
        dw[i] = d_prev;
        nu_m = nu_p;
        q_left = q;
    }
    back_substitute(Q, cw, dw, p.st, p.n);
}

/* Crank-Nicolson over tau of dQ/dt = L Q in the viscoelastic vessels v0 .. v1-1 */
void viscous_half_steps(hemo_sim *s, int64_t v0, int64_t v1, const double *UbQ_exp,
                        const double *UbQ_imp, double tau) {
    for (int64_t v = v0; v < v1; v++)
        if (viscous(s, v)) viscous_cn_vessel(s, v, UbQ_exp, UbQ_imp, 0.5 * tau, s->visc_c,
                                             s->visc_rhs);
}

/* visc_rhs = h L(A) Q in the viscoelastic vessels v0 .. v1-1 (CNAB's explicit half) */
void viscous_explicit(hemo_sim *s, int64_t v0, int64_t v1, double h) {
    for (int64_t v = v0; v < v1; v++) {
        if (!viscous(s, v)) continue;
        int64_t st = s->a.vstart[v];
        for (int64_t i = st; i < st + s->a.vn[v]; i++) s->visc_rhs[i] = 0.0;
        viscous_apply(s, v, h, s->visc_rhs);
    }
}

/* Q <- (I - h L)^{-1} (Q + visc_rhs) in the viscoelastic vessels v0 .. v1-1 (CNAB's
 * implicit half) */
void viscous_implicit(hemo_sim *s, int64_t v0, int64_t v1, double h) {
    for (int64_t v = v0; v < v1; v++)
        if (viscous(s, v)) viscous_solve(s, v, h, s->visc_rhs, s->visc_c);
}

/* openBF 2.8's viscous operator (its src/solver.jl), for the models imported from it: after
 * the hyperbolic step, (I - a L) Q1 = (I + a L) Q0 over the n cells of a vessel, with
 * a_i = Cv_i dt / dz^2, (L Q)_i = a_{i-1} Q_{i-1} - 2 a_i Q_i + a_{i+1} Q_{i+1} and
 * zero-gradient end rows (the missing neighbour is the end cell itself).  It is
 * Crank-Nicolson with the full coefficient on both halves: the diffusion 2 Cv d2Q/dx2,
 * twice the linearised Kelvin-Voigt term (docs/method.md).  cw, dw: n doubles of scratch.
 * The operations follow openBF's order (its right-hand side, its diagonal); the solve is
 * the Thomas algorithm (openBF's Tridiagonal solve pivots on none of these diagonally
 * dominant rows: the same elimination up to round-off). */
void openbf_viscous_step(int64_t n, const double *Cv, double dt, double dz, double *Q,
                         double *cw, double *dw) {
    if (n < 2) return;  /* one cell: both neighbours are itself, L Q = 0 */
    double h = dt / (dz * dz);
    double c_prev = 0.0, d_prev = 0.0;
    for (int64_t i = 0; i < n; i++) {
        double a = Cv[i] * h;
        double a_lo = i > 0 ? Cv[i - 1] * h : 0.0, a_up = i < n - 1 ? Cv[i + 1] * h : 0.0;
        double diag = 1.0 + 2.0 * a;
        double rhs = (1.0 - 2.0 * a) * Q[i];
        if (i == 0) {
            diag -= a;
            rhs += a_up * Q[i + 1] + a * Q[i];
        } else if (i == n - 1) {
            diag -= a;
            rhs += a_lo * Q[i - 1] + a * Q[i];
        } else {
            rhs += a_lo * Q[i - 1] + a_up * Q[i + 1];
        }
        double lower = -a_lo, upper = -a_up;
        double inv = 1.0 / (diag - lower * c_prev);
        c_prev = upper * inv;
        d_prev = (rhs - lower * d_prev) * inv;
        cw[i] = c_prev;
        dw[i] = d_prev;
    }
    back_substitute(Q, cw, dw, 0, n);
}

/* openbf_viscous_step over the openBF-form vessels v0 .. v1-1 */
void viscous_openbf(hemo_sim *s, int64_t v0, int64_t v1, double dt) {
    const hemo_arrays *a = &s->a;
    int64_t nc = a->n_cells;
    for (int64_t v = v0; v < v1; v++) {
        int64_t st = a->vstart[v];
        if (ROW(a->cp, C_VISC, nc)[st] != VISC_OPENBF) continue;
        openbf_viscous_step(a->vn[v], ROW(a->cp, C_CV, nc) + st, dt, ROW(a->cp, C_DZ, nc)[st],
                            a->Q + st, s->visc_c + st, s->visc_rhs + st);
    }
}

/* The boundary flows `ahead` seconds after now, linear through the last two steps' (the
 * port state row S_QPREV: the flows one step, dt_prev, ago), then S_QPREV <- UbQ. */
void extrapolated_end_flows(hemo_sim *s, double ahead, double *out) {
    const hemo_arrays *a = &s->a;
    double dt_prev = a->clock[CLK_DT_PREV];
    double *prev = ROW(a->pstate, S_QPREV, a->n_ends);
    double f = dt_prev > 0.0 ? ahead / dt_prev : 0.0;
    for (int64_t e = 0; e < a->n_ends; e++) {
        out[e] = a->UbQ[e] + f * (a->UbQ[e] - prev[e]);
        prev[e] = a->UbQ[e];
    }
}
