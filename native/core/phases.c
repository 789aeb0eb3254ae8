/* The passes of a step, each a *phase*: the tasks g = 0 .. n_groups-1 of one pass, each on
 * its own group of vessels or boundary tasks, independent of each other.  Each vessel
 * touches only its own cells, faces and lam_v entry, each boundary task only its own ends,
 * so the result does not depend on how the groups are spread over threads (bit-identical
 * for any thread count).  The phase's parameters are s->par[0 .. 2]. */
#include "internal.h"

static void hancock_vessels(hemo_sim *s, int64_t v0, int64_t v1, double dt) {
    for (int64_t v = v0; v < v1; v++) hancock_vessel(s, v, dt);
}

/* The AB2 update of vessels v0 .. v1-1, after tracing their ends' outgoing invariants in
 * U^n (an end's invariant reads its own vessel only). */
static void ab2_vessels(hemo_sim *s, int64_t v0, int64_t v1, double dt, double c1, double c2) {
    for (int64_t e = 2 * v0; e < 2 * v1; e++) end_invariants(s, e, dt, s->w_out, s->w_out, 0);
    for (int64_t v = v0; v < v1; v++) ab2_update(s, v, dt, c1, c2);
}

static void flux_vessels(hemo_sim *s, int64_t v0, int64_t v1) {
    for (int64_t v = v0; v < v1; v++) s->lam_v[v] = vessel_fluxes(s, v);
}

void run_task(hemo_sim *s, int kind, int64_t g) {
    const int64_t *vg = s->a.groups, *tg = s->a.task_groups;
    group_work *gw = &s->gw[g];
    double *p = s->par;
    switch (kind) {
    case PH_HANCOCK_BOUNDARIES:
        gw->status = hancock_boundaries(s, tg[g], tg[g + 1], p[0], p[1], gw->scr, &gw->residual,
                                        gw->info);
        break;
    case PH_HANCOCK_VESSELS: hancock_vessels(s, vg[g], vg[g + 1], p[0]); break;
    case PH_BOUNDARIES:
        gw->status = boundaries_in_scratch(s, tg[g], tg[g + 1], p[0], s->a.UbA, s->a.UbQ,
                                           s->w_out, s->cap_p, s->cap_r, gw->scr, &gw->residual,
                                           gw->info, s->UbQ_old, p[1]);
        break;
    case PH_FLUX_VESSELS: flux_vessels(s, vg[g], vg[g + 1]); break;
    case PH_AB2_VESSELS: ab2_vessels(s, vg[g], vg[g + 1], p[0], p[1], p[2]); break;
    case PH_VISCOUS_OPENING:  /* the ends' flows at t, then extrapolated to t + dt/2 */
        viscous_half_steps(s, vg[g], vg[g + 1], s->a.UbQ, s->qb_mid, p[0]);
        break;
    case PH_VISCOUS_CLOSING:  /* the ends' flows at t + dt/2, then t + dt */
        viscous_half_steps(s, vg[g], vg[g + 1], s->UbQ_half, s->a.UbQ, p[0]);
        break;
    case PH_VISCOUS_EXPLICIT: viscous_explicit(s, vg[g], vg[g + 1], p[0]); break;
    case PH_VISCOUS_IMPLICIT: viscous_implicit(s, vg[g], vg[g + 1], p[0]); break;
    case PH_VISCOUS_OPENBF: viscous_openbf(s, vg[g], vg[g + 1], p[0]); break;
    default: break;
    }
}

static void team_task_entry(void *ctx, int kind, int64_t g) { run_task(ctx, kind, g); }

/* Run a phase: on the team when there is more than one group, else its tasks in order. */
void run_phase(hemo_sim *s, int kind, double p0, double p1, double p2) {
    s->par[0] = p0;
    s->par[1] = p1;
    s->par[2] = p2;
    int64_t n = s->a.n_groups;
    if (n > 1 && !s->team) s->team = team_start((int)n, team_task_entry, s);
    if (s->team) {
        team_run_phase(s->team, kind, n);
        return;
    }
    for (int64_t g = 0; g < n; g++) run_task(s, kind, g);
}

/* OK, or the status of the first group that failed, its report copied to info (and its
 * Newton residual kept): the groups split the tasks in order, so this is the report the
 * serial solve would give. */
int first_group_failure(hemo_sim *s, int64_t *info) {
    for (int64_t g = 0; g < s->a.n_groups; g++) {
        group_work *gw = &s->gw[g];
        if (gw->status != OK) {
            for (int j = 0; j < 3; j++) info[j] = gw->info[j];
            s->newton_res = gw->residual;
            return gw->status;
        }
    }
    return OK;
}
