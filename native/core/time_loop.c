/* The time loop: advance the network to exactly t_end, sampling the probes on the way.
 *
 * Hancock step: dt from the last step's face speeds; the boundary states at t + dt/2 and
 * t + dt from the characteristics of U^n; one pass per vessel (predictor, fluxes,
 * update); the port volumes and states.  AB2 step: the face fluxes of U^n and the CFL dt;
 * the outgoing invariants; one pass per vessel; the port volumes and states; the new
 * boundary states.  A Kelvin-Voigt wall adds its implicit term around each step. */
#include "internal.h"

/* One MUSCL-Hancock step; returns the Courant-1 time step of the new state (the next
 * step's dt / cfl), or 0 on failure with info set. */
static double hancock_step(hemo_sim *s, double t, double dt, int64_t *info) {
    const hemo_arrays *a = &s->a;
    run_phase(s, PH_HANCOCK_BOUNDARIES, t, dt, 0.0);
    if (first_group_failure(s, info) != OK) return 0.0;
    run_phase(s, PH_HANCOCK_VESSELS, dt, 0.0, 0.0);
    double dt1 = courant_time_step(s, info);
    if (dt1 == 0.0) return 0.0;
    for (int64_t e = 0; e < a->n_ends; e++) {
        double dv = dt * s->UbQ_half[e];
        a->vol[e] += dv;
        integrate_port_state(a, e, dv, dt);
    }
    return dt1;
}

/* The first AB2 step: Heun (second order, one-step), so AB2 starts from a true Phi^{n-1}.
 * Entered with the face fluxes of U^0 and the outgoing invariants in w_out; leaves
 * Phi(U^0) in PhiA_prev, PhiQ_prev. */
static int heun_bootstrap(hemo_sim *s, double t, double dt, double cfl, int64_t *info) {
    const hemo_arrays *a = &s->a;
    double *A = a->A, *Q = a->Q;
    int64_t N = a->n_cells;
    for (int64_t v = 0; v < a->n_vessels; v++) cell_rates(s, v, a->PhiA_prev, a->PhiQ_prev);
    for (int64_t i = 0; i < N; i++) {
        s->A_old[i] = A[i];
        s->Q_old[i] = Q[i];
        A[i] = s->A_old[i] + dt * a->PhiA_prev[i];
        Q[i] = s->Q_old[i] + dt * a->PhiQ_prev[i];
    }
    /* predictor boundary states at t + dt (the port states are still those of t) */
    double *scr = s->gw[0].scr;
    int status = solve_tasks(s, 0, a->n_tasks, t + dt, s->w_out, a->UbA, a->UbQ, s->cap_p,
                             s->cap_r, scr + SCR_DH * s->scr_stride,
                             scr + SCR_DA * s->scr_stride, &s->newton_res, info, s->UbQ_old, dt);
    if (status != OK) return status;
    for (int64_t v = 0; v < a->n_vessels; v++) s->lam_v[v] = vessel_fluxes(s, v);
    flux_time_step(s, cfl, info);
    if (info[1] != OK) return (int)info[1];
    for (int64_t v = 0; v < a->n_vessels; v++) cell_rates(s, v, s->PhiA, s->PhiQ);
    for (int64_t i = 0; i < N; i++) {
        A[i] = s->A_old[i] + 0.5 * dt * (a->PhiA_prev[i] + s->PhiA[i]);
        Q[i] = s->Q_old[i] + 0.5 * dt * (a->PhiQ_prev[i] + s->PhiQ[i]);
    }
    for (int64_t e = 0; e < a->n_ends; e++) {
        double dv = 0.5 * dt * (s->UbQ_old[e] + a->UbQ[e]);
        a->vol[e] += dv;
        integrate_port_state(a, e, dv, dt);
    }
    return OK;
}

/* One AB2 step (Heun on the first), entered with the face fluxes of U^n. */
static int ab2_step(hemo_sim *s, double t, double dt, double cfl, int64_t *info) {
    const hemo_arrays *a = &s->a;
    double *clock = a->clock;
    double *qprev = ROW(a->pstate, S_QPREV, a->n_ends);
    int64_t NE = a->n_ends;
    for (int64_t e = 0; e < NE; e++) {
        s->UbQ_old[e] = a->UbQ[e];
        /* the capacitors over this step, from their state at t: the boundary states at
         * t + dt take them through these lines (Heun's predictor too) */
        capacitor_line(a, e, dt, s->cap_p, s->cap_r);
    }
    if (clock[CLK_STARTED] == 0.0) {
        for (int64_t e = 0; e < NE; e++) end_invariants(s, e, dt, s->w_out, s->w_out, 0);
        int status = heun_bootstrap(s, t, dt, cfl, info);
        if (status != OK) return status;
        clock[CLK_STARTED] = 1.0;
    } else {
        double r = dt / clock[CLK_DT_PREV];
        double c1 = 1.0 + 0.5 * r;
        double c2 = -0.5 * r;
        run_phase(s, PH_AB2_VESSELS, dt, c1, c2);
        for (int64_t e = 0; e < NE; e++) {
            double dv = dt * (c1 * s->UbQ_old[e] + c2 * qprev[e]);
            a->vol[e] += dv;
            integrate_port_state(a, e, dv, dt);
        }
    }
    for (int64_t e = 0; e < NE; e++) qprev[e] = s->UbQ_old[e];
    run_phase(s, PH_BOUNDARIES, t + dt, dt, 0.0);  /* UbQ_old: the ends' flows at t */
    return first_group_failure(s, info);
}

/* (A, Q) at every probe: the blend (1-w) X[i0] + w X[i1] of two points, a point >= 0 a
 * cell and < 0 the boundary state of end -point-1 */
static void probe_states(const hemo_sim *s, double *aq) {
    const hemo_arrays *a = &s->a;
    for (int64_t p = 0; p < a->n_probes; p++) {
        double ap = 0.0, qp = 0.0;
        for (int m = 0; m < 2; m++) {
            int64_t idx = a->probe_cells[2 * p + m];
            double wgt = m == 1 ? a->probe_weights[p] : 1.0 - a->probe_weights[p];
            if (wgt == 0.0) continue;
            if (idx >= 0) {
                ap += wgt * a->A[idx];
                qp += wgt * a->Q[idx];
            } else {
                ap += wgt * a->UbA[-idx - 1];
                qp += wgt * a->UbQ[-idx - 1];
            }
        }
        aq[2 * p] = ap;
        aq[2 * p + 1] = qp;
    }
}

/* The wall's viscous part of the pressure at area A changing at dA/dt: Kelvin-Voigt
 * (Gamma / (A0 sqrt(A))) dA/dt, k = Gamma / A0; openBF's writer C_v rho / A dA/dt, k = C_v rho */
double viscous_pressure(double term, double k, double area, double dadt) {
    if (term == VISC_OPENBF) return k / area * dadt;
    return k / sqrt(area) * dadt;
}

/* sample k of every probe, linear in time between the states before and after a step; the
 * pressure is the total one (elastic + the wall's viscous part, with dA/dt of the step),
 * the elastic part beside it */
static void write_sample(const hemo_sim *s, double theta, const double *aq_old,
                         const double *aq_new, double *out, int64_t k) {
    const hemo_arrays *a = &s->a;
    for (int64_t p = 0; p < a->n_probes; p++) {
        double ap = (1.0 - theta) * aq_old[2 * p] + theta * aq_new[2 * p];
        double qp = (1.0 - theta) * aq_old[2 * p + 1] + theta * aq_new[2 * p + 1];
        const double *par = a->probe_par + N_PROBE_PAR * p;
        double *o = out + (k * a->n_probes + p) * N_SAMPLE_VALUES;
        double p_elastic = pressure(ap, par[PR_G], par[PR_A0M], par[PR_P0], par[PR_M]);
        o[SMP_P] = p_elastic;
        if (par[PR_VISC_K] != 0.0)
            o[SMP_P] = p_elastic + viscous_pressure(par[PR_VISC_TERM], par[PR_VISC_K], ap,
                                                    s->probe_dadt[p]);
        o[SMP_Q] = qp;
        o[SMP_A] = ap;
        o[SMP_U] = qp / ap;
        o[SMP_P_ELASTIC] = p_elastic;
    }
}

/* Does any probe sit on a viscous wall (its pressure then needs dA/dt at every step)? */
static int has_viscous_probes(const hemo_sim *s) {
    for (int64_t p = 0; p < s->a.n_probes; p++)
        if (s->a.probe_par[N_PROBE_PAR * p + PR_VISC_K] != 0.0) return 1;
    return 0;
}

/* dA/dt at every probe over the step of dt that led from aq_old to aq_new */
static void probe_rates(const hemo_sim *s, double dt) {
    for (int64_t p = 0; p < s->a.n_probes; p++)
        s->probe_dadt[p] = (s->aq_new[2 * p] - s->aq_old[2 * p]) / dt;
}

static void record_fields(const hemo_sim *s, double *field_A, double *field_Q,
                          int64_t n_field_rows, int64_t k) {
    const hemo_arrays *a = &s->a;
    if (n_field_rows <= k) return;
    for (int64_t m = 0; m < a->n_field_cells; m++) {
        field_A[k * a->n_field_cells + m] = a->A[a->field_cells[m]];
        field_Q[k * a->n_field_cells + m] = a->Q[a->field_cells[m]];
    }
}

int advance_body(hemo_sim *s, int integrator, double t_end, double sample_t0,
                 double sample_dt, int64_t n_samples, int64_t max_steps, double cfl,
                 double *samples, double *field_A, double *field_Q, int64_t n_field_rows,
                 int64_t *info) {
    const hemo_arrays *a = &s->a;
    double *clock = a->clock;
    int viscous = has_viscous_wall(s, VISC_KELVIN_VOIGT);
    int openbf_walls = has_viscous_wall(s, VISC_OPENBF);
    int viscous_probes = has_viscous_probes(s);
    int viscous_walls = viscous || openbf_walls;
    double *end_dadt = ROW(a->pstate, S_DADT, a->n_ends);
    int64_t k_sample = 0;
    /* the first sample may coincide with the current time */
    while (k_sample < n_samples && sample_t0 + (double)k_sample * sample_dt <= clock[CLK_T] + 1e-12) {
        probe_states(s, s->aq_new);
        write_sample(s, 1.0, s->aq_new, s->aq_new, samples, k_sample);
        record_fields(s, field_A, field_Q, n_field_rows, k_sample);
        k_sample++;
    }
    int64_t steps = 0;
    while (clock[CLK_T] < t_end - 1e-14 * py_max(1.0, fabs(t_end))) {
        double t = clock[CLK_T];
        double dt;
        if (integrator == INT_HANCOCK) {
            if (clock[CLK_STARTED] == 0.0) {
                clock[CLK_DT1] = initial_courant_step(s, info);
                if (clock[CLK_DT1] == 0.0) return (int)info[1];
                clock[CLK_STARTED] = 1.0;
            }
            dt = cfl * clock[CLK_DT1];
        } else {
            run_phase(s, PH_FLUX_VESSELS, 0.0, 0.0, 0.0);
            dt = flux_time_step(s, cfl, info);
            if (info[1] != OK) return (int)info[1];
            /* smooth growth keeps variable-step AB2 stable after a shortened step */
            if (clock[CLK_STARTED] > 0.0 && dt > 1.25 * clock[CLK_DT_PREV])
                dt = 1.25 * clock[CLK_DT_PREV];
        }
        double remaining = t_end - t;
        if (dt >= remaining) dt = remaining;
        else if (2.0 * dt > remaining) dt = 0.5 * remaining;
        int sampling = k_sample < n_samples
            && sample_t0 + (double)k_sample * sample_dt <= t + dt + 1e-12;
        if (sampling || viscous_probes) probe_states(s, s->aq_old);
        if (viscous_walls) memcpy(s->UbA_start, a->UbA, (size_t)a->n_ends * sizeof(double));
        if (viscous) {  /* the Kelvin-Voigt wall's term, explicit part */
            if (integrator == INT_HANCOCK) {  /* Strang: the first half, ends at t, t + dt/2 */
                extrapolated_end_flows(s, 0.5 * dt, s->qb_mid);
                run_phase(s, PH_VISCOUS_OPENING, 0.5 * dt, 0.0, 0.0);
            } else {  /* CNAB: dt/2 L(A^n) Q^n, kept for the implicit half after the step */
                run_phase(s, PH_VISCOUS_EXPLICIT, 0.5 * dt, 0.0, 0.0);
            }
        }
        if (integrator == INT_HANCOCK) {
            double dt1 = hancock_step(s, t, dt, info);
            if (dt1 == 0.0) return (int)info[1];
            clock[CLK_DT1] = dt1;
        } else {
            int status = ab2_step(s, t, dt, cfl, info);
            if (status != OK) return status;
        }
        if (viscous)  /* the implicit part, with the boundary states at t + dt */
            run_phase(s, integrator == INT_HANCOCK ? PH_VISCOUS_CLOSING : PH_VISCOUS_IMPLICIT,
                      0.5 * dt, 0.0, 0.0);
        if (openbf_walls)  /* openBF's operator, in its place: after the whole step */
            run_phase(s, PH_VISCOUS_OPENBF, dt, 0.0, 0.0);
        clock[CLK_T] = t + dt;
        clock[CLK_DT_PREV] = dt;
        clock[CLK_STEPS] += 1.0;
        steps++;
        if (viscous_probes) {
            probe_states(s, s->aq_new);
            probe_rates(s, dt);
        }
        if (viscous_walls)  /* the ports' dA/dt, for their pressure on a viscous wall */
            for (int64_t e = 0; e < a->n_ends; e++) end_dadt[e] = (a->UbA[e] - s->UbA_start[e]) / dt;
        if (sampling) {
            if (!viscous_probes) probe_states(s, s->aq_new);
            while (k_sample < n_samples) {
                double ts = sample_t0 + (double)k_sample * sample_dt;
                if (ts > clock[CLK_T] + 1e-12) break;
                write_sample(s, (ts - t) / dt, s->aq_old, s->aq_new, samples, k_sample);
                record_fields(s, field_A, field_Q, n_field_rows, k_sample);
                k_sample++;
            }
        }
        if (steps >= max_steps) {
            info[1] = ERR_MAXSTEPS;
            return ERR_MAXSTEPS;
        }
    }
    clock[CLK_T] = t_end;
    return OK;
}
