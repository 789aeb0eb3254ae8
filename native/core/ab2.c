/* The review's second-order Adams-Bashforth on the semi-discrete rates:
 * U += dt (c1 Phi^n + c2 Phi^{n-1}), c1 = 1 + r/2, c2 = -r/2, r = dt / dt_prev (variable
 * step), started by one Heun step (time_loop.c) so that AB2 begins from a true Phi^{n-1}. */
#include "internal.h"


static inline void ab2_loop(double *restrict A, double *restrict Q,
                            double *restrict PhiA_prev, double *restrict PhiQ_prev,
                            const double *restrict FA, const double *restrict FQ,
                            const double *restrict kr, double inv_dz, double dt, double c1,
                            double c2, int64_t st, int64_t n, int64_t f0) {
    for (int64_t j = 0; j < n; j++) {
        int64_t i = st + j, f = f0 + j;
        double ai = A[i], qi = Q[i];
        double phia = -(FA[f + 1] - FA[f]) * inv_dz;
        double phiq = -(FQ[f + 1] - FQ[f]) * inv_dz - kr[i] * qi / ai;
        A[i] = ai + dt * (c1 * phia + c2 * PhiA_prev[i]);
        Q[i] = qi + dt * (c1 * phiq + c2 * PhiQ_prev[i]);
        PhiA_prev[i] = phia;
        PhiQ_prev[i] = phiq;
    }
}

/* ab2_loop of a tapered vessel: the source has the taper's terms too */
static void tapered_ab2_loop(double *restrict A, double *restrict Q,
                             double *restrict PhiA_prev, double *restrict PhiQ_prev,
                             const double *restrict FA, const double *restrict FQ,
                             const double *restrict kr, taper_rows tr, double inv_dz,
                             double inv_rho, double dt, double c1, double c2, int64_t st,
                             int64_t n, int64_t f0) {
    for (int64_t j = 0; j < n; j++) {
        int64_t i = st + j, f = f0 + j;
        double ai = A[i], qi = Q[i];
        double phia = -(FA[f + 1] - FA[f]) * inv_dz;
        double phiq = -(FQ[f + 1] - FQ[f]) * inv_dz - kr[i] * qi / ai
            + taper_source(&tr, ai, i, inv_rho);
        A[i] = ai + dt * (c1 * phia + c2 * PhiA_prev[i]);
        Q[i] = qi + dt * (c1 * phiq + c2 * PhiQ_prev[i]);
        PhiA_prev[i] = phia;
        PhiQ_prev[i] = phiq;
    }
}

/* The AB2 update of vessel v in place from its face fluxes, keeping Phi^n for the next
 * step (the rates are formed here, so a step reads each cell once more). */
void ab2_update(hemo_sim *s, int64_t v, double dt, double c1, double c2) {
    const hemo_arrays *a = &s->a;
    int64_t st = a->vstart[v], n = a->vn[v], f0 = st + v, nc = a->n_cells;
    double inv_dz = 1.0 / ROW(a->cp, C_DZ, nc)[st];
    const double *kr = ROW(a->cp, C_KR, nc);
    double *A = a->A, *Q = a->Q, *PhiA_prev = a->PhiA_prev, *PhiQ_prev = a->PhiQ_prev;
    if (ROW(a->cp, C_TAPER, nc)[st] == 0.0) {
        ab2_loop(A, Q, PhiA_prev, PhiQ_prev, s->FA, s->FQ, kr, inv_dz, dt, c1, c2, st, n, f0);
        return;
    }
    tapered_ab2_loop(A, Q, PhiA_prev, PhiQ_prev, s->FA, s->FQ, kr, taper_rows_of(a), inv_dz,
                     1.0 / s->rho, dt, c1, c2, st, n, f0);
}
