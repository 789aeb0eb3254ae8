/* A stenosis: a two-end node whose total pressure drops by the Young-Tsai law,
 *     q_1 + q_2 = 0,    H_1 - H_2 = R_v Q + R_t |Q| Q + L dQ/dt   (Q = q_1),
 * with the coefficients R_v, R_t and the inertance L = K_u rho L_s / A0 beside the
 * upstream end (E_STEN_RV, E_STEN_RT, E_STEN_L; their formulas: src/hemo_fmu/stenosis.py).
 * dQ/dt is implicit: (Q - Q_then) / h, Q_then the flow h seconds before.  Newton on the
 * two areas, the 2 x 2 Jacobian solved exactly. */
#include "internal.h"

static inline end_terms stenosis_end(const hemo_arrays *a, double area, double w, int64_t e,
                                     double rho) {
    int64_t n = a->n_ends;
    const double *ep = a->ep;
    return end_state(area, w, ROW(ep, E_BETA, n)[e], ROW(ep, E_SQRTA0, n)[e],
                     ROW(ep, E_P0, n)[e], ROW(ep, E_M, n)[e], rho);
}

/* The boundary states of the ends e1 (upstream), e2; returns the Newton iterations used
 * (STENOSIS_MAX_IT + 1 if it did not converge, res[0] = the last residual). */
int64_t solve_stenosis(const hemo_arrays *a, int64_t e1, int64_t e2, const double *w_out,
                       double *UbA, double *UbQ, double rho, double *res, const double *q_then,
                       double h) {
    int64_t n = a->n_ends;
    double Rv = ROW(a->ep, E_STEN_RV, n)[e1];
    double Rt = ROW(a->ep, E_STEN_RT, n)[e1];
    /* the inertance over the time since q_then: L / h, and L q_then / h (outward at e1) */
    double L = h > 0.0 ? ROW(a->ep, E_STEN_L, n)[e1] : 0.0;
    double Lh = L != 0.0 ? L / h : 0.0;
    double q1_then = L != 0.0 ? (e1 % 2 == 1 ? 1.0 : -1.0) * q_then[e1] : 0.0;
    double resid = 0.0;
    for (int64_t it = 0; it < STENOSIS_MAX_IT; it++) {
        double a1 = UbA[e1], a2 = UbA[e2];
        end_terms s1 = stenosis_end(a, a1, w_out[e1], e1, rho);
        end_terms s2 = stenosis_end(a, a2, w_out[e2], e2, rho);
        double drop = Rv * s1.q + Rt * fabs(s1.q) * s1.q;
        if (L != 0.0) drop += Lh * (s1.q - q1_then);
        double f1 = s1.q + s2.q;
        double f2 = s1.H - s2.H - drop;
        resid = fabs(f1) / (fabs(s1.q) + fabs(s2.q) + 1e-30) + fabs(f2) / (fabs(s1.H) + 1.0);
        /* J = [[dq1, dq2], [dH1 - drop'(q1) dq1, -dH2]] */
        double slope = Rv + 2.0 * Rt * fabs(s1.q);
        if (L != 0.0) slope += Lh;
        double j21 = s1.dH - slope * s1.dq;
        double det = -s1.dq * s2.dH - s2.dq * j21;
        double d1 = (-f1 * -s2.dH + s2.dq * f2) / det;
        double d2 = (-f2 * s1.dq + j21 * f1) / det;
        double n1 = a1 + d1, n2 = a2 + d2;
        UbA[e1] = n1 > 0.0 ? n1 : 0.5 * a1;
        UbA[e2] = n2 > 0.0 ? n2 : 0.5 * a2;
        int small = fabs(d1) <= NEWTON_LAST_STEP * a1 && fabs(d2) <= NEWTON_LAST_STEP * a2;
        if (small || resid < 1e-14) {
            int64_t ends[2] = {e1, e2};
            node_flows(a, ends, 2, w_out, UbA, UbQ, rho);
            return it + 1;
        }
    }
    res[0] = resid;
    return STENOSIS_MAX_IT + 1;
}
