/* Port laws: every vessel end that is not a junction, solved through its outgoing
 * characteristic (docs/method.md, "Ports").
 *
 * A port gets the outgoing invariant w of its end (outward orientation: w = s u + (2/m) c,
 * s = -1 proximal, +1 distal) and returns the boundary state (A, Q) satisfying both the
 * invariant and its law: a flow (Newton), a pressure (explicit), a reflection coefficient
 * (explicit, exact inverse), a Thevenin source behind a resistance with an optional valve
 * (Newton), a 3-element Windkessel (a Thevenin source of its capacitor, implicit).  Q is
 * always in the vessel's direction (proximal -> distal). */
#include "internal.h"

#define NEWTON_MAX_IT 50

static double port_value(const hemo_arrays *a, int64_t e, double t) {
    const double *ep = a->ep;
    int64_t n = a->n_ends;
    int64_t w = (int64_t)ROW(ep, E_WF, n)[e];
    if (w < 0) return ROW(ep, E_VALUE, n)[e];
    return waveform_value(a, w, t);
}

/* Solve A (w - (2/m) k A^(m/2)) = q_out on the subsonic branch; -1 if impossible. */
static inline double outward_flow_newton(double q_out, double w, double k, double a_guess,
                                         double m) {
    double a = a_guess;
    double wf = invariant_factor(m);
    for (int it = 0; it < NEWTON_MAX_IT; it++) {
        double c = k * speed_power(a, m);
        double f = a * (w - wf * c) - q_out;
        double df = w - (wf + 1.0) * c;  /* u_out - c < 0 on the subsonic branch */
        if (df >= 0.0) {
            a = 1.5 * a;  /* pushed onto the supersonic side: step back up */
            continue;
        }
        double a_new = a - f / df;
        if (a_new <= 0.0) a_new = 0.5 * a;
        if (fabs(a_new - a) <= NEWTON_LAST_STEP * a) return a_new;
        a = a_new;
    }
    return -1.0;
}

double area_for_outward_flow(double q_out, double w, double k, double a_guess,
                                    double m) {
    if (m == 0.5) return outward_flow_newton(q_out, w, k, a_guess, 0.5);
    return outward_flow_newton(q_out, w, k, a_guess, m);
}

/* Solve P(A) - R A (w - (2/m) c(A)) = p_src (increasing while subsonic); -1 on failure. */
static inline double thevenin_newton(double p_src, double R, double w, double k, double G,
                                     double A0m, double p0, double a_guess, double m) {
    double a = a_guess;
    double wf = invariant_factor(m);
    for (int it = 0; it < NEWTON_MAX_IT; it++) {
        double c = k * speed_power(a, m);
        double f = pressure(a, G, A0m, p0, m) - R * a * (w - wf * c) - p_src;
        double df = pressure_slope(a, G, m) - R * (w - (wf + 1.0) * c);
        double a_new = a - f / df;
        if (a_new <= 0.0) a_new = 0.5 * a;
        if (fabs(a_new - a) <= NEWTON_LAST_STEP * a) return a_new;
        a = a_new;
    }
    return -1.0;
}

double area_for_thevenin(double p_src, double R, double w, double k, double G,
                                double A0m, double p0, double a_guess, double m) {
    if (m == 0.5) return thevenin_newton(p_src, R, w, k, G, A0m, p0, a_guess, 0.5);
    return thevenin_newton(p_src, R, w, k, G, A0m, p0, a_guess, m);
}

static int port_failed(int64_t e, int64_t *info) {
    info[0] = e;
    info[1] = ERR_PORT;
    return ERR_PORT;
}

/* The boundary state of port end e at time t, from its outgoing invariant w_out[e].  A
 * Windkessel sees its capacitor as the line P_C = p_cap[e] + r_cap[e] q (capacitor_line).
 * Reads and writes end e only (and info on failure): ports can be solved on any thread. */
int solve_port(const hemo_arrays *a, int64_t e, double t, const double *w_out, double *UbA,
               double *UbQ, const double *p_cap, const double *r_cap, double rho,
               int64_t *info) {
    const double *ep = a->ep;
    int64_t n = a->n_ends;
#define EP(row) ROW(ep, row, n)[e]
    int64_t kind = a->ekind[e];
    double sgn = e % 2 == 1 ? 1.0 : -1.0;
    double w = w_out[e];
    double beta = EP(E_BETA);
    double m = EP(E_M);
    double k = sqrt(beta / (2.0 * rho));
    if (kind == K_FLOW) {
        double q = port_value(a, e, t);
        double area = area_for_outward_flow(sgn * q, w, k, UbA[e], m);
        if (area <= 0.0) return port_failed(e, info);
        UbA[e] = area;
        UbQ[e] = q;
    } else if (kind == K_PRESSURE) {
        double p = port_value(a, e, t);
        double area = area_from_pressure(p, beta, EP(E_SQRTA0), EP(E_P0), m);
        if (area <= 0.0) return port_failed(e, info);
        UbA[e] = area;
        UbQ[e] = sgn * outward_flow(area, w, k, m);
    } else if (kind == K_REFLECTIVE) {
        double w0 = invariant_factor(m) * EP(E_C0);
        double v = -w0 - EP(E_RT) * (w - w0);
        double area = area_from_invariants(w, v, beta, rho, m);
        UbA[e] = area;
        UbQ[e] = sgn * area * 0.5 * (w + v);
    } else {
        double R = EP(E_R), p_src;
        if (kind == K_WINDKESSEL) {
            p_src = p_cap[e];
            R += r_cap[e];
        } else {
            p_src = EP(E_PS);
        }
        int closed = EP(E_OPEN) == 0.0;
        double area = UbA[e], q = 0.0;
        if (!closed) {
            area = area_for_thevenin(p_src, R, w, k, beta, EP(E_SQRTA0), EP(E_P0), UbA[e], m);
            if (area <= 0.0) return port_failed(e, info);
            q = sgn * outward_flow(area, w, k, m);
            /* a one-way valve passes forward (proximal -> distal) flow only */
            closed = EP(E_VALVE) != 0.0 && q < 0.0;
        }
        if (closed) {
            double c = 0.5 * m * w;  /* q_out = 0  <=>  w = (2/m) c(A) */
            area = area_from_wave_speed(c, k, m);
            q = 0.0;
        }
        UbA[e] = area;
        UbQ[e] = q;
    }
#undef EP
    return OK;
}

/* P_C after dt of C dP_C/dt = q_in - (P_C - P_out)/R2 with q_in held: the exact solution,
 * relaxing towards P_out + R2 q_in with time constant R2 C, for any dt (explicit Euler
 * oscillated once R2 C < dt/2).  expm1 keeps the small-dt limit accurate. */
double relaxed_capacitor_pressure(double p_c, double q_in, double dt, double R2, double C,
                                  double p_out) {
    double p_eq = p_out + R2 * q_in;
    return p_c - (p_eq - p_c) * expm1(-dt / (R2 * C));
}

/* The Windkessel capacitor of end e, h after now, as a line in the inflow q held over h:
 * P_C(t + h) = p_cap[e] + r_cap[e] q.  The boundary solve takes the capacitor implicitly
 * through it; fed a pressure from the last step's inflow instead, a capacitor with R2 C
 * shorter than the step answers with R2 times a lagged flow, a growing two-step mode. */
void capacitor_line(const hemo_arrays *a, int64_t e, double h, double *p_cap, double *r_cap) {
    if (a->ekind[e] != K_WINDKESSEL) return;
    int64_t n = a->n_ends;
    double R2 = ROW(a->ep, E_R2, n)[e];
    double C = ROW(a->ep, E_C, n)[e];
    p_cap[e] = relaxed_capacitor_pressure(ROW(a->pstate, S_PC, n)[e], 0.0, h, R2, C,
                                          ROW(a->ep, E_POUT, n)[e]);
    r_cap[e] = -R2 * expm1(-h / (R2 * C));
}

/* A port's own state after the volume dv (vessel direction) passed it in dt.  Windkessel:
 * the capacitor solved exactly with the inflow dv/dt the step moved; what left through R2
 * is what the capacitor did not store, so tree + Windkessel conserve volume to round-off. */
void integrate_port_state(const hemo_arrays *a, int64_t e, double dv, double dt) {
    if (a->ekind[e] != K_WINDKESSEL || !(dt > 0.0)) return;
    int64_t n = a->n_ends;
    double sgn = e % 2 == 1 ? 1.0 : -1.0;
    double v_in = sgn * dv;
    double C = ROW(a->ep, E_C, n)[e];
    double *pc = ROW(a->pstate, S_PC, n) + e;
    double p_old = *pc;
    double p_new = relaxed_capacitor_pressure(p_old, v_in / dt, dt, ROW(a->ep, E_R2, n)[e], C,
                                              ROW(a->ep, E_POUT, n)[e]);
    ROW(a->pstate, S_VOUT, n)[e] += v_in - C * (p_new - p_old);
    *pc = p_new;
}
