/* MUSCL-Hancock: the one-step predictor-corrector (docs/method.md, "MUSCL-Hancock").
 *
 * Predictor: both edges of cell i move by (dt/2) [-(F(U_i^+) - F(U_i^-))/dz + S(U_i)].  In
 * a uniform vessel the flux difference goes through the Jacobian at the cell centre,
 * J(U_i) (U^+ - U^-) with dF2/dA = c^2 - u^2, dF2/dQ = 2u; a tapered vessel keeps the
 * exact difference, which cancels the taper source at rest (well-balanced).  Corrector:
 * the Rusanov fluxes of the predicted edge states, the source at t + dt/2. */
#include "internal.h"

/* the predictor of a uniform vessel through the Jacobian (c^2 = k2 A^m); plain arrays
 * that share no memory (restrict), so that the loop vectorises */
static inline void uniform_loop(const double *restrict A, const double *restrict Q,
                                const double *restrict kr, const double *restrict slopeA,
                                const double *restrict slopeQ, double *restrict hA,
                                double *restrict hQ, double k2, double h, double half_dt,
                                int64_t st, int64_t n, double m) {
    for (int64_t i = st; i < st + n; i++) {
        double area = A[i];
        double u = Q[i] / area;
        double c2 = k2 * area_power(area, m);
        hA[i] = -h * slopeQ[i];
        hQ[i] = -h * ((c2 - u * u) * slopeA[i] + 2.0 * u * slopeQ[i]) - half_dt * kr[i] * u;
    }
}

static inline void uniform_predictor(hemo_sim *s, const double *kr, double k2, double h,
                                     double half_dt, int64_t st, int64_t n, double m) {
    uniform_loop(s->a.A, s->a.Q, kr, s->slopeA, s->slopeQ, s->hA, s->hQ, k2, h, half_dt, st,
                 n, m);
}

/* the predictor of a tapered (elastic) vessel: the exact flux difference, which cancels
 * the taper source at rest */
static void tapered_predictor(const double *restrict A, const double *restrict Q,
                              const double *restrict dev, const double *restrict slopeA,
                              const double *restrict slopeQ, double *restrict hA,
                              double *restrict hQ, const double *restrict beta_f,
                              const double *restrict a0_f, const double *restrict kr,
                              taper_rows tr, double rho, double inv_dz, double half_dt,
                              int64_t st, int64_t n, int64_t f0) {
    double inv_rho = 1.0 / rho;
    for (int64_t j = 0; j < n; j++) {
        int64_t i = st + j, f = f0 + j;
        double aM = a0_f[f] + dev[i] - 0.5 * slopeA[i];
        double aP = a0_f[f + 1] + dev[i] + 0.5 * slopeA[i];
        double qM = Q[i] - 0.5 * slopeQ[i];
        double qP = Q[i] + 0.5 * slopeQ[i];
        double area = A[i];
        double src = -kr[i] * Q[i] / area + taper_source(&tr, area, i, inv_rho);
        hA[i] = -half_dt * slopeQ[i] * inv_dz;
        hQ[i] = half_dt * ((momentum_flux(aM, qM, beta_f[f], rho, 0.5)
                            - momentum_flux(aP, qP, beta_f[f + 1], rho, 0.5)) * inv_dz + src);
    }
}

/* the elastic law's predictor */
static void elastic_predictor(hemo_sim *s, int64_t st, int64_t n, int64_t f0, double dt) {
    const hemo_arrays *a = &s->a;
    int64_t nc = a->n_cells, nf = a->n_faces;
    const double *beta_f = ROW(a->fp, F_BETA, nf), *a0_f = ROW(a->fp, F_A0, nf);
    const double *kr = ROW(a->cp, C_KR, nc);
    double rho = s->rho;
    double inv_dz = 1.0 / ROW(a->cp, C_DZ, nc)[st];
    double half_dt = 0.5 * dt;
    if (ROW(a->cp, C_TAPER, nc)[st] == 0.0) {
        double k2 = beta_f[f0] * (0.5 / rho);  /* c^2 = k2 sqrt(A) */
        uniform_predictor(s, kr, k2, half_dt * inv_dz, half_dt, st, n, 0.5);
        return;
    }
    tapered_predictor(a->A, a->Q, s->dev, s->slopeA, s->slopeQ, s->hA, s->hQ, beta_f, a0_f, kr,
                      taper_rows_of(a), rho, inv_dz, half_dt, st, n, f0);
}

/* U^{n+1} = U^n - dt/dz (F_{i+1/2} - F_{i-1/2}) + dt S(U^{n+1/2}) */
static inline void update_loop(double *restrict A, double *restrict Q, const double *restrict hA,
                               const double *restrict hQ, const double *restrict FA,
                               const double *restrict FQ, const double *restrict kr,
                               double dt_dz, double dt, int64_t st, int64_t n, int64_t f0) {
    for (int64_t j = 0; j < n; j++) {
        int64_t i = st + j, f = f0 + j;
        double a_half = A[i] + hA[i];
        double q_half = Q[i] + hQ[i];
        double src = -kr[i] * q_half / a_half;
        A[i] -= dt_dz * (FA[f + 1] - FA[f]);
        Q[i] += -dt_dz * (FQ[f + 1] - FQ[f]) + dt * src;
    }
}

/* update_loop of a tapered vessel: the source has the taper's terms too */
static void tapered_update(double *restrict A, double *restrict Q, const double *restrict hA,
                           const double *restrict hQ, const double *restrict FA,
                           const double *restrict FQ, const double *restrict kr, taper_rows tr,
                           double inv_rho, double dt_dz, double dt, int64_t st, int64_t n,
                           int64_t f0) {
    for (int64_t j = 0; j < n; j++) {
        int64_t i = st + j, f = f0 + j;
        double a_half = A[i] + hA[i];
        double q_half = Q[i] + hQ[i];
        double src = -kr[i] * q_half / a_half;
        src += taper_source(&tr, a_half, i, inv_rho);
        A[i] -= dt_dz * (FA[f + 1] - FA[f]);
        Q[i] += -dt_dz * (FQ[f + 1] - FQ[f]) + dt * src;
    }
}

static void hancock_update(hemo_sim *s, int64_t st, int64_t n, int64_t f0, double dt) {
    const hemo_arrays *a = &s->a;
    int64_t nc = a->n_cells;
    double dt_dz = dt / ROW(a->cp, C_DZ, nc)[st];
    const double *kr = ROW(a->cp, C_KR, nc);
    if (ROW(a->cp, C_TAPER, nc)[st] == 0.0) {
        update_loop(a->A, a->Q, s->hA, s->hQ, s->FA, s->FQ, kr, dt_dz, dt, st, n, f0);
        return;
    }
    tapered_update(a->A, a->Q, s->hA, s->hQ, s->FA, s->FQ, kr, taper_rows_of(a), 1.0 / s->rho,
                   dt_dz, dt, st, n, f0);
}

/* One MUSCL-Hancock step of vessel v; lam_v[v] = its largest face speed (-1 if unhealthy).
 * The end cells' slopes use the boundary states at t; the boundary faces carry the
 * physical flux of the boundary states at t + dt/2, time-centred like the interior fluxes,
 * and the port volumes are dt times that flux: exactly the volume the update moved. */
void hancock_vessel(hemo_sim *s, int64_t v, double dt) {
    const hemo_arrays *a = &s->a;
    int64_t st = a->vstart[v], n = a->vn[v], f0 = st + v, e0 = 2 * v;
    int64_t nc = a->n_cells, nf = a->n_faces;
    const double *beta_f = ROW(a->fp, F_BETA, nf);
    double rho = s->rho;
    hancock_slopes(s, v);
    double m = ROW(a->cp, C_M, nc)[st];
    if (m == 0.5) {
        elastic_predictor(s, st, n, f0, dt);
    } else {  /* the other laws: uniform vessels (the scenario refuses a tapered one) */
        double half_dt = 0.5 * dt;
        uniform_predictor(s, ROW(a->cp, C_KR, nc), beta_f[f0] * (0.5 / rho),
                          half_dt * (1.0 / ROW(a->cp, C_DZ, nc)[st]), half_dt, st, n, m);
    }
    double lam = hancock_interior_fluxes(s, st, n, f0, m);
    s->FA[f0] = s->UbQ_half[e0];
    s->FQ[f0] = momentum_flux(s->UbA_half[e0], s->UbQ_half[e0], beta_f[f0], rho, m);
    s->FA[f0 + n] = s->UbQ_half[e0 + 1];
    s->FQ[f0 + n] = momentum_flux(s->UbA_half[e0 + 1], s->UbQ_half[e0 + 1], beta_f[f0 + n], rho, m);
    s->lam_v[v] = lam;
    if (lam < 0.0) return;
    hancock_update(s, st, n, f0, dt);
    /* a vessel of one cell has no interior face: its speed comes from the cell itself */
    if (n == 1) s->lam_v[v] = cell_speed_max(s, v);
}
