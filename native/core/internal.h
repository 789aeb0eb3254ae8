/* What the core's files share: the simulation, its scratch, and each file's functions. */
#ifndef HEMO_INTERNAL_H
#define HEMO_INTERNAL_H

#include <stdint.h>
#include <string.h>

#include "hemo_core.h"
#include "layout.h"
#include "tube_law.h"
#include "team.h"

/* Rows of a thread group's private boundary scratch: the invariants over dt and dt/2, the
 * capacitors' lines, the states at t + dt/2 and t + dt while Newton iterates on them, and
 * the junctions' Newton terms.  Each group's block is padded to whole cache lines. */
enum { SCR_W, SCR_W_HALF, SCR_P_CAP, SCR_R_CAP, SCR_A_HALF, SCR_Q_HALF, SCR_A, SCR_Q, SCR_DH,
       SCR_DA, N_SCRATCH_ROWS };

typedef struct group_work {
    double *scr;      /* N_SCRATCH_ROWS rows of `stride` */
    double residual;  /* a failed Newton solve's last residual */
    int64_t info[3];  /* where, Newton iterations, status of the group's last phase */
    int status;
    char pad[64];     /* no two groups' reports share a cache line */
} group_work;

struct hemo_sim {
    hemo_arrays a;
    /* per cell */
    double *slopeA, *slopeQ, *dev, *PhiA, *PhiQ, *A_old, *Q_old, *hA, *hQ, *visc_rhs, *visc_c;
    /* per face */
    double *FA, *FQ, *LAM, *SUB;
    /* per end */
    double *w_out, *UbA_old, *UbQ_old, *UbA_half, *UbQ_half, *qb_mid, *cap_p, *cap_r, *UbA_start;
    /* per probe: (A, Q) before and after a step, and dA/dt over the last step */
    double *aq_old, *aq_new, *probe_dadt;
    /* per vessel: the largest characteristic speed (-1: unhealthy) */
    double *lam_v;
    group_work *gw;
    int64_t scr_stride;
    double newton_res;
    /* the call in progress (what every phase's tasks read) */
    double rho, par[3];
    team *team;
};

/* the row r of a parameter array with n entries per row */
#define ROW(arr, r, n) ((arr) + (int64_t)(r) * (n))

/* The taper source's rows of the cell parameters (fetched once per vessel). */
typedef struct taper_rows {
    const double *bal, *dbeta, *sqrta0, *beta, *dsqrta0;
} taper_rows;

static inline taper_rows taper_rows_of(const hemo_arrays *a) {
    int64_t nc = a->n_cells;
    taper_rows t = {ROW(a->cp, C_BAL, nc), ROW(a->cp, C_DBETA, nc), ROW(a->cp, C_SQRTA0, nc),
                    ROW(a->cp, C_BETA, nc), ROW(a->cp, C_DSQRTA0, nc)};
    return t;
}

/* The momentum source of A0(z), beta(z) plus the rest-state balance (well-balancing). */
static inline double taper_source(const taper_rows *t, double area, int64_t i, double inv_rho) {
    double sa = sqrt(area);
    return t->bal[i] - (t->dbeta[i] * (2.0 / 3.0 * area * sa - area * t->sqrta0[i])
                        - t->beta[i] * area * t->dsqrta0[i]) * inv_rho;
}

/* waveforms.c */
double waveform_at(const int64_t *wf_kind, const int64_t *wf_ptr, const double *wf_t,
                   const double *wf_v, const double *wf_par, int64_t w, double t);
double waveform_value(const hemo_arrays *a, int64_t w, double t);
/* ports.c */
double area_for_outward_flow(double q_out, double w, double k, double a_guess, double m);
double area_for_thevenin(double p_src, double R, double w, double k, double G, double A0m,
                         double p0, double a_guess, double m);
double relaxed_capacitor_pressure(double p_c, double q_in, double dt, double R2, double C,
                                  double p_out);
void capacitor_line(const hemo_arrays *a, int64_t e, double h, double *p_cap, double *r_cap);
void integrate_port_state(const hemo_arrays *a, int64_t e, double dv, double dt);
int solve_port(const hemo_arrays *a, int64_t e, double t, const double *w_out, double *UbA,
               double *UbQ, const double *p_cap, const double *r_cap, double rho,
               int64_t *info);
/* junctions.c, stenosis.c */
void node_flows(const hemo_arrays *a, const int64_t *ends, int64_t count, const double *w_out,
                const double *UbA, double *UbQ, double rho);
/* q_then, h: the ends' flows h seconds before t_new (a stenosis's inertance) */
int solve_node(const hemo_arrays *a, int64_t nd, const double *w_out, double *UbA,
               double *UbQ, double rho, double *dH_end, double *dA_end, double *res,
               int64_t *info, const double *q_then, double h);
int64_t solve_stenosis(const hemo_arrays *a, int64_t e1, int64_t e2, const double *w_out,
                       double *UbA, double *UbQ, double rho, double *res, const double *q_then,
                       double h);
#define STENOSIS_MAX_IT 40
/* boundaries.c */
void end_invariants(const hemo_sim *s, int64_t e, double dt, double *w_out, double *w_half,
                    int half);
int solve_tasks(const hemo_sim *s, int64_t k0, int64_t k1, double t_new, const double *w_out,
                double *UbA, double *UbQ, const double *p_cap, const double *r_cap,
                double *dH, double *dA, double *res, int64_t *info, const double *q_then,
                double h);
int boundaries_in_scratch(hemo_sim *s, int64_t k0, int64_t k1, double t_new, double *UbA,
                          double *UbQ, const double *w_out, const double *p_cap,
                          const double *r_cap, double *scr, double *res, int64_t *info,
                          const double *q_then, double h);
int hancock_boundaries(hemo_sim *s, int64_t k0, int64_t k1, double t, double dt, double *scr,
                       double *res, int64_t *info);
/* fluxes.c */
double faces_health(const double *restrict LAM, const double *restrict SUB, int64_t f0,
                    int64_t n);
double hancock_interior_fluxes(hemo_sim *s, int64_t st, int64_t n, int64_t f0, double m);
void hancock_slopes(hemo_sim *s, int64_t v);
double vessel_fluxes(hemo_sim *s, int64_t v);
double flux_time_step(hemo_sim *s, double cfl, int64_t *info);
double courant_time_step(hemo_sim *s, int64_t *info);
double initial_courant_step(hemo_sim *s, int64_t *info);
double cell_speed_max(const hemo_sim *s, int64_t v);
void cell_rates(const hemo_sim *s, int64_t v, double *PhiA, double *PhiQ);
/* hancock.c, ab2.c */
void hancock_vessel(hemo_sim *s, int64_t v, double dt);
void ab2_update(hemo_sim *s, int64_t v, double dt, double c1, double c2);
/* viscous.c */
int has_viscous_wall(const hemo_sim *s, double term);
void openbf_viscous_step(int64_t n, const double *Cv, double dt, double dz, double *Q,
                         double *cw, double *dw);
void viscous_openbf(hemo_sim *s, int64_t v0, int64_t v1, double dt);
void viscous_half_steps(hemo_sim *s, int64_t v0, int64_t v1, const double *UbQ_exp,
                        const double *UbQ_imp, double tau);
void viscous_explicit(hemo_sim *s, int64_t v0, int64_t v1, double h);
void viscous_implicit(hemo_sim *s, int64_t v0, int64_t v1, double h);
void extrapolated_end_flows(hemo_sim *s, double ahead, double *out);
/* phases.c: the passes of a step, each a set of independent tasks (one per group) */
enum { PH_HANCOCK_BOUNDARIES = 1, PH_HANCOCK_VESSELS, PH_BOUNDARIES, PH_FLUX_VESSELS,
       PH_AB2_VESSELS, PH_VISCOUS_OPENING, PH_VISCOUS_CLOSING, PH_VISCOUS_EXPLICIT,
       PH_VISCOUS_IMPLICIT, PH_VISCOUS_OPENBF };
void run_task(hemo_sim *s, int kind, int64_t g);
void run_phase(hemo_sim *s, int kind, double p0, double p1, double p2);
int first_group_failure(hemo_sim *s, int64_t *info);
/* time_loop.c */
double viscous_pressure(double term, double k, double area, double dadt);
int advance_body(hemo_sim *s, int integrator, double t_end, double sample_t0,
                 double sample_dt, int64_t n_samples, int64_t max_steps, double cfl,
                 double *samples, double *field_A, double *field_Q, int64_t n_field_rows,
                 int64_t *info);

#endif
