/* The general junction: any number of vessel ends meeting at a node, one node per call.
 *
 * With each end's outgoing invariant w_e fixed, the node asks for mass conservation,
 * sum_e q_e(A_e) = 0, and one total pressure, H_e(A_e) = H_1 (docs/method.md,
 * "Junctions").  Newton with the analytic Jacobian, whose arrow structure is eliminated
 * onto the first end's area in O(n).  A node whose first end is marked E_STEN is a
 * stenosis (stenosis.c). */
#include "internal.h"

#define JUNCTION_MAX_IT 40

/* end_state with end e's own law (the elastic exponent as the constant 1/2) */
static inline end_terms junction_end_terms(const hemo_arrays *a, double area, double w,
                                           int64_t e, double rho) {
    int64_t n = a->n_ends;
    const double *ep = a->ep;
    double m = ROW(ep, E_M, n)[e];
    double G = ROW(ep, E_BETA, n)[e], A0m = ROW(ep, E_SQRTA0, n)[e], p0 = ROW(ep, E_P0, n)[e];
    if (m == 0.5) return end_state(area, w, G, A0m, p0, 0.5, rho);
    return end_state(area, w, G, A0m, p0, m, rho);
}

/* The ends' flows from their areas and invariants (after a node converged). */
void node_flows(const hemo_arrays *a, const int64_t *ends, int64_t count, const double *w_out,
                const double *UbA, double *UbQ, double rho) {
    int64_t n = a->n_ends;
    for (int64_t j = 0; j < count; j++) {
        int64_t e = ends[j];
        double sgn = e % 2 == 1 ? 1.0 : -1.0;
        double k = sqrt(ROW(a->ep, E_BETA, n)[e] / (2.0 * rho));
        UbQ[e] = sgn * outward_flow(UbA[e], w_out[e], k, ROW(a->ep, E_M, n)[e]);
    }
}

/* Solve node nd; on failure info = [node, ERR_JUNCTION, iterations], res[0] = residual.
 * dH_end, dA_end: per-end scratch.  Reads and writes the node's own ends only. */
int solve_node(const hemo_arrays *a, int64_t nd, const double *w_out, double *UbA,
               double *UbQ, double rho, double *dH_end, double *dA_end, double *res,
               int64_t *info, const double *q_then, double h) {
    int64_t lo = a->node_ptr[nd], hi = a->node_ptr[nd + 1];
    const int64_t *ends = a->node_end;
    if (ROW(a->ep, E_STEN, a->n_ends)[ends[lo]] != 0.0) {
        int64_t its = solve_stenosis(a, ends[lo], ends[lo + 1], w_out, UbA, UbQ, rho, res,
                                     q_then, h);
        if (its > STENOSIS_MAX_IT) {
            info[0] = nd;
            info[1] = ERR_JUNCTION;
            info[2] = STENOSIS_MAX_IT;
            return ERR_JUNCTION;
        }
        return OK;
    }
    int converged = 0;
    double resid = 0.0;
    for (int it = 0; it < JUNCTION_MAX_IT; it++) {
        /* residuals and Jacobian entries, eliminated onto the first end's area */
        int64_t e1 = ends[lo];
        end_terms t1 = junction_end_terms(a, UbA[e1], w_out[e1], e1, rho);
        double mass = t1.q, num = 0.0, den = t1.dq, qscale = fabs(t1.q), hmax = 0.0;
        double h1 = t1.dH;
        for (int64_t j = lo + 1; j < hi; j++) {
            int64_t e = ends[j];
            end_terms te = junction_end_terms(a, UbA[e], w_out[e], e, rho);
            mass += te.q;
            qscale += fabs(te.q);
            double dH = te.H - t1.H;
            if (fabs(dH) > hmax) hmax = fabs(dH);
            double r = te.dq / te.dH;
            num += r * dH;
            den += h1 * r;
            dH_end[e] = dH;  /* kept for the update below, at the same linearisation point */
            dA_end[e] = te.dH;
        }
        resid = fabs(mass) / (qscale + 1e-30) + hmax / (fabs(t1.H) + 1.0);
        double d1 = (-mass + num) / den;
        double a_old = UbA[e1];
        int small = fabs(d1) <= NEWTON_LAST_STEP * a_old;
        double a_new = a_old + d1;
        UbA[e1] = a_new > 0.0 ? a_new : 0.5 * a_old;
        for (int64_t j = lo + 1; j < hi; j++) {
            int64_t e = ends[j];
            double de = (h1 * d1 - dH_end[e]) / dA_end[e];
            a_old = UbA[e];
            small = small && fabs(de) <= NEWTON_LAST_STEP * a_old;
            a_new = a_old + de;
            UbA[e] = a_new > 0.0 ? a_new : 0.5 * a_old;
        }
        if (small || resid < 1e-14) {
            converged = 1;
            break;
        }
    }
    if (!converged) {
        info[0] = nd;
        info[1] = ERR_JUNCTION;
        info[2] = JUNCTION_MAX_IT;
        res[0] = resid;
        return ERR_JUNCTION;
    }
    node_flows(a, ends + lo, hi - lo, w_out, UbA, UbQ, rho);
    return OK;
}
