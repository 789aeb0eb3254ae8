/* The core's API: create a simulation over the caller's arrays, advance it, free it. */
#include <math.h>
#include <stdlib.h>

#include "internal.h"

int hemo_core_abi(void) { return HEMO_CORE_ABI; }

double hemo_relaxed_capacitor_pressure(double p_c, double q_in, double h, double R2, double C,
                                       double p_out) {
    return relaxed_capacitor_pressure(p_c, q_in, h, R2, C, p_out);
}

/* compensated (Neumaier) summation: the volume balance of a run is checked to 1e-10 of the
 * inflow, which a plain running sum over 1e5 cells would not hold */
double hemo_vessel_volume(int64_t n, const double *A, const double *dz) {
    double sum = 0.0, c = 0.0;
    for (int64_t i = 0; i < n; i++) {
        double x = A[i] * dz[i], t = sum + x;
        c += fabs(sum) >= fabs(x) ? (sum - t) + x : (x - t) + sum;
        sum = t;
    }
    return sum + c;
}

static double *zeros(int64_t n) { return calloc((size_t)(n > 0 ? n : 1), sizeof(double)); }

hemo_sim *hemo_create(const hemo_arrays *arrays) {
    hemo_sim *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->a = *arrays;
    const hemo_arrays *a = &s->a;
    int64_t nc = a->n_cells, nf = a->n_faces, ne = a->n_ends;
    double **cells[] = {&s->slopeA, &s->slopeQ, &s->dev, &s->PhiA, &s->PhiQ, &s->A_old,
                        &s->Q_old, &s->hA, &s->hQ, &s->visc_rhs, &s->visc_c};
    double **faces[] = {&s->FA, &s->FQ, &s->LAM, &s->SUB};
    double **ends[] = {&s->w_out, &s->UbA_old, &s->UbQ_old, &s->UbA_half, &s->UbQ_half,
                       &s->qb_mid, &s->cap_p, &s->cap_r, &s->UbA_start};
    int ok = 1;
    for (size_t k = 0; k < sizeof cells / sizeof *cells; k++) ok &= (*cells[k] = zeros(nc)) != NULL;
    for (size_t k = 0; k < sizeof faces / sizeof *faces; k++) ok &= (*faces[k] = zeros(nf)) != NULL;
    for (size_t k = 0; k < sizeof ends / sizeof *ends; k++) ok &= (*ends[k] = zeros(ne)) != NULL;
    ok &= (s->aq_old = zeros(2 * a->n_probes)) != NULL;
    ok &= (s->aq_new = zeros(2 * a->n_probes)) != NULL;
    ok &= (s->probe_dadt = zeros(a->n_probes)) != NULL;
    ok &= (s->lam_v = zeros(a->n_vessels)) != NULL;
    /* each group's scratch block padded to whole cache lines (8 doubles), so that no two
     * groups share one */
    s->scr_stride = (ne + 7) / 8 * 8 + 8;
    int64_t n_groups = a->n_groups > 0 ? a->n_groups : 1;
    s->gw = calloc((size_t)n_groups, sizeof *s->gw);
    ok &= s->gw != NULL;
    for (int64_t g = 0; ok && g < n_groups; g++)
        ok &= (s->gw[g].scr = zeros(N_SCRATCH_ROWS * s->scr_stride)) != NULL;
    if (!ok) {
        hemo_free(s);
        return NULL;
    }
    return s;
}

void hemo_free(hemo_sim *s) {
    if (!s) return;
    team_stop(s->team);
    double *owned[] = {s->slopeA, s->slopeQ, s->dev, s->PhiA, s->PhiQ, s->A_old, s->Q_old,
                       s->hA, s->hQ, s->visc_rhs, s->visc_c, s->FA, s->FQ, s->LAM, s->SUB,
                       s->w_out, s->UbA_old, s->UbQ_old, s->UbA_half, s->UbQ_half, s->qb_mid,
                       s->cap_p, s->cap_r, s->UbA_start, s->aq_old, s->aq_new, s->probe_dadt,
                       s->lam_v};
    for (size_t k = 0; k < sizeof owned / sizeof *owned; k++) free(owned[k]);
    if (s->gw) {
        int64_t n_groups = s->a.n_groups > 0 ? s->a.n_groups : 1;
        for (int64_t g = 0; g < n_groups; g++) free(s->gw[g].scr);
        free(s->gw);
    }
    free(s);
}

int hemo_threads(const hemo_sim *s) { return s->team ? (int)s->a.n_groups : 1; }

int hemo_advance(hemo_sim *s, double t_end, double sample_t0, double sample_dt,
                 int64_t n_samples, int64_t max_steps, double cfl, double rho, int integrator,
                 double *samples, double *field_A, double *field_Q, int64_t n_field_rows,
                 int64_t *info, double *residual) {
    if (!s || !info || (n_samples > 0 && !samples)
        || (integrator != INT_HANCOCK && integrator != INT_AB2)) {
        if (info) info[1] = ERR_ARGUMENT;
        return ERR_ARGUMENT;
    }
    s->rho = rho;
    s->newton_res = 0.0;
    int status = advance_body(s, integrator, t_end, sample_t0, sample_dt, n_samples, max_steps,
                              cfl, samples, field_A, field_Q, n_field_rows, info);
    if (s->team) team_rest(s->team);
    if (residual) *residual = s->newton_res;
    return status;
}
