/* The vessel ends: outgoing characteristics traced back into the vessels, and the
 * boundary tasks (one port end, or one junction node) that turn them into boundary states. */
#include "internal.h"

/* Linear interpolation of w at the foot: between the boundary (z = 0, wb) and the end
 * cell's centre (dz/2, w1), or between the centres of the end cell and its neighbour. */
static inline double foot_value(double wb, double w1, double w2, double foot, double dz) {
    if (foot <= 0.5 * dz) return wb + (w1 - wb) * foot / (0.5 * dz);
    return w1 + (w2 - w1) * (foot - 0.5 * dz) / dz;
}

/* The outgoing invariant of end e at t + dt (w_out[e]; at t + dt/2 in w_half[e] too when
 * `half`): in the end's outward orientation w = s u + (2/m) c, carried relative to the
 * rest value c0, is the value at t at the foot of the characteristic, (s u + c) dt inside
 * the vessel, plus the friction it meets on the way.  Reads end e's boundary state and its
 * vessel's end cells, writes entry e only. */
void end_invariants(const hemo_sim *s, int64_t e, double dt, double *w_out, double *w_half,
                    int half) {
    const hemo_arrays *a = &s->a;
    int64_t v = e / 2;
    int distal = (int)(e % 2);
    double sgn = distal ? 1.0 : -1.0;
    int64_t n = a->vn[v], nc = a->n_cells, ne = a->n_ends;
    int64_t i1, i2;
    if (distal) {
        i1 = a->vstart[v] + n - 1;
        i2 = n > 1 ? i1 - 1 : i1;
    } else {
        i1 = a->vstart[v];
        i2 = n > 1 ? i1 + 1 : i1;
    }
    double rho = s->rho;
    const double *cp = a->cp;
    double beta_e = ROW(a->ep, E_BETA, ne)[e];
    double c0_e = ROW(a->ep, E_C0, ne)[e];
    double m = ROW(a->ep, E_M, ne)[e];
    double wf = invariant_factor(m);
    double ab = a->UbA[e];
    double cb = wave_speed(ab, beta_e, rho, m);
    double ub = sgn * a->UbQ[e] / ab;
    double wb = ub + wf * (cb - c0_e);
    double a1 = a->A[i1];
    double w1 = sgn * a->Q[i1] / a1
        + wf * (wave_speed(a1, ROW(cp, C_BETA, nc)[i1], rho, m) - ROW(cp, C_C0, nc)[i1]);
    double dz = ROW(cp, C_DZ, nc)[i1];
    double foot = (ub + cb) * dt;
    double w2 = w1;
    if (foot > 0.5 * dz)
        w2 = sgn * a->Q[i2] / a->A[i2]
            + wf * (wave_speed(a->A[i2], ROW(cp, C_BETA, nc)[i2], rho, m) - ROW(cp, C_C0, nc)[i2]);
    /* friction acts along the characteristic too: dw/dt = s du/dt = -s K_R u / A, taken at
     * the end cell; without it the traced state lags the flux by O(dt) in steady flow */
    double drift = sgn * ROW(cp, C_KR, nc)[i1] * a->Q[i1] / (a1 * a1);
    w_out[e] = foot_value(wb, w1, w2, foot, dz) + wf * c0_e - dt * drift;
    if (half) w_half[e] = foot_value(wb, w1, w2, 0.5 * foot, dz) + wf * c0_e - 0.5 * dt * drift;
}

/* The boundary tasks k0 .. k1-1 at t_new.  A task touches only its own ends, so task
 * ranges can go to different threads; all of them in order is the serial solve, and its
 * first failure is the one reported. */
int solve_tasks(const hemo_sim *s, int64_t k0, int64_t k1, double t_new, const double *w_out,
                double *UbA, double *UbQ, const double *p_cap, const double *r_cap,
                double *dH, double *dA, double *res, int64_t *info, const double *q_then,
                double h) {
    const hemo_arrays *a = &s->a;
    for (int64_t k = k0; k < k1; k++) {
        int64_t nd = a->task_node[k];
        int status;
        if (nd < 0)
            status = solve_port(a, a->task_end[a->task_ptr[k]], t_new, w_out, UbA, UbQ, p_cap,
                                r_cap, s->rho, info);
        else
            status = solve_node(a, nd, w_out, UbA, UbQ, s->rho, dH, dA, res, info, q_then, h);
        if (status != OK) return status;
    }
    return OK;
}

/* solve_tasks k0 .. k1-1, Newton iterating in a group's own scratch from the states in
 * UbA, UbQ, each result written back once: a junction's ends lie anywhere in the end
 * arrays, and two threads iterating in place on neighbouring entries pass cache lines
 * back and forth at every iteration. */
int boundaries_in_scratch(hemo_sim *s, int64_t k0, int64_t k1, double t_new, double *UbA,
                          double *UbQ, const double *w_out, const double *p_cap,
                          const double *r_cap, double *scr, double *res, int64_t *info,
                          const double *q_then, double h) {
    const hemo_arrays *a = &s->a;
    int64_t st = s->scr_stride;
    double *a_new = scr + SCR_A * st, *q_new = scr + SCR_Q * st;
    for (int64_t m = a->task_ptr[k0]; m < a->task_ptr[k1]; m++) {
        int64_t e = a->task_end[m];
        a_new[e] = UbA[e];
        q_new[e] = UbQ[e];
    }
    int status = solve_tasks(s, k0, k1, t_new, w_out, a_new, q_new, p_cap, r_cap,
                             scr + SCR_DH * st, scr + SCR_DA * st, res, info, q_then, h);
    if (status != OK) return status;
    for (int64_t m = a->task_ptr[k0]; m < a->task_ptr[k1]; m++) {
        int64_t e = a->task_end[m];
        UbA[e] = a_new[e];
        UbQ[e] = q_new[e];
    }
    return OK;
}

/* The boundary tasks k0 .. k1-1 of a Hancock step: their ends' outgoing invariants traced
 * in U^n over dt and dt/2, then their boundary states at t + dt/2 (UbA_half, UbQ_half:
 * the fluxes) and t + dt (UbA, UbQ: the next step's slopes); UbA_old, UbQ_old keep the
 * states at t.  Reads only the cells, so task ranges can run on different threads while
 * no vessel is updated. */
int hancock_boundaries(hemo_sim *s, int64_t k0, int64_t k1, double t, double dt, double *scr,
                       double *res, int64_t *info) {
    const hemo_arrays *a = &s->a;
    int64_t st = s->scr_stride;
    double *w_out = scr + SCR_W * st, *w_half = scr + SCR_W_HALF * st;
    double *p_cap = scr + SCR_P_CAP * st, *r_cap = scr + SCR_R_CAP * st;
    double *a_half = scr + SCR_A_HALF * st, *q_half = scr + SCR_Q_HALF * st;
    double *UbA = a->UbA, *UbQ = a->UbQ;
    for (int64_t m = a->task_ptr[k0]; m < a->task_ptr[k1]; m++) {
        int64_t e = a->task_end[m];
        end_invariants(s, e, dt, w_out, w_half, 1);
        a_half[e] = UbA[e];
        q_half[e] = UbQ[e];
        capacitor_line(a, e, 0.5 * dt, p_cap, r_cap);
    }
    /* the states at t are UbA, UbQ during the half solve (it iterates in a_half, q_half) */
    int status = solve_tasks(s, k0, k1, t + 0.5 * dt, w_half, a_half, q_half, p_cap, r_cap,
                             scr + SCR_DH * st, scr + SCR_DA * st, res, info, UbQ, 0.5 * dt);
    if (status != OK) return status;
    for (int64_t m = a->task_ptr[k0]; m < a->task_ptr[k1]; m++) {
        int64_t e = a->task_end[m];
        capacitor_line(a, e, dt, p_cap, r_cap);
        s->UbA_old[e] = UbA[e];
        s->UbQ_old[e] = UbQ[e];
        s->UbA_half[e] = a_half[e];
        s->UbQ_half[e] = q_half[e];
        double guess = 2.0 * a_half[e] - UbA[e];  /* Newton starts from t, t + dt/2 extrapolated */
        if (guess > 0.0) UbA[e] = guess;
    }
    return boundaries_in_scratch(s, k0, k1, t + dt, UbA, UbQ, w_out, p_cap, r_cap, scr, res,
                                 info, s->UbQ_old, dt);
}
