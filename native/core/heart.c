/* The left heart: a time-varying elastance ventricle with mitral and aortic valves
 * (hemo_lumped.h; the model and its sources: src/hemo_fmu/lumped/heart.py).
 *
 *   P_lv = E(t) (V_lv - V0),  E(t) = E_min + (E_max - E_min) e(t mod T)
 *
 * e the double-Hill activation normalised to peak 1.  The mitral valve, an ideal diode with
 * resistance R_mv fed from P_la, is integrated with backward Euler in V_lv on sub-steps of at
 * most dt_max (stable for any step); the aortic valve is the tree's (the heart exports
 * P_src = P_lv behind R = R_av) and the tree's step-mean aortic flow Q_ao removes exactly
 * Q_ao h, so heart + tree conserve volume to round-off. */
#include <math.h>

#include "lumped_internal.h"

static const char *const HEART_PARAM_NAMES[HEMO_HEART_N_PARAMS] = {
    "period", "E_max", "E_min", "V0", "m1", "m2", "tau1", "tau2", "R_mv", "R_av",
    "P_la_default", "V_lv0", "dt_max"};
static const char *const HEART_STATE_NAMES[HEMO_HEART_N_STATE] = {
    "t", "V_lv", "V_mv", "V_ao", "Q_mv",
    "activation_peak", "peak_m1", "peak_m2", "peak_tau1", "peak_tau2"};

HEMO_API const char *hemo_heart_param_name(int i) {
    return i >= 0 && i < HEMO_HEART_N_PARAMS ? HEART_PARAM_NAMES[i] : NULL;
}

HEMO_API const char *hemo_heart_state_name(int i) {
    return i >= 0 && i < HEMO_HEART_N_STATE ? HEART_STATE_NAMES[i] : NULL;
}

HEMO_API int hemo_heart_check(const double *p, char *msg, size_t msg_len) {
    static const int positive[] = {HEMO_HEART_P_PERIOD, HEMO_HEART_P_E_MAX, HEMO_HEART_P_E_MIN,
                                   HEMO_HEART_P_M1,     HEMO_HEART_P_M2,    HEMO_HEART_P_TAU1,
                                   HEMO_HEART_P_TAU2,   HEMO_HEART_P_R_MV,  HEMO_HEART_P_R_AV,
                                   HEMO_HEART_P_V_LV0,  HEMO_HEART_P_DT_MAX};
    for (size_t k = 0; k < sizeof positive / sizeof positive[0]; k++) {
        double v = p[positive[k]];
        if (!(isfinite(v) && v > 0.0))
            return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_PARAMETER,
                               "heart parameter %s = %s must be a positive finite number",
                               HEART_PARAM_NAMES[positive[k]], lumped_repr(v).s);
    }
    /* orders of magnitude off: a unit slip (E_max = 1e300 ran to P_lv = -1.4e285 Pa) */
    static const int expected[][2] = {{HEMO_HEART_P_PERIOD, LUMPED_PERIOD},
                                      {HEMO_HEART_P_E_MAX, LUMPED_ELASTANCE},
                                      {HEMO_HEART_P_E_MIN, LUMPED_ELASTANCE}};
    for (size_t k = 0; k < sizeof expected / sizeof expected[0]; k++) {
        char problem[HEMO_LUMPED_MSG_LEN];
        if (lumped_implausible(p[expected[k][0]], expected[k][1], problem, sizeof problem))
            return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_PARAMETER, "heart parameter %s: %s",
                               HEART_PARAM_NAMES[expected[k][0]], problem);
    }
    double period = p[HEMO_HEART_P_PERIOD], dt_max = p[HEMO_HEART_P_DT_MAX];
    if (dt_max < period * 1e-6) /* 1e-300 s: a doStep that never returns */
        return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_PARAMETER,
                           "heart parameter dt_max = %s s is below period / 1e6 (%s s): a macro "
                           "step would take millions of internal steps; give dt_max of about "
                           "1e-4 s",
                           lumped_g(3, dt_max).s, lumped_g(3, period * 1e-6).s);
    if (p[HEMO_HEART_P_E_MIN] >= p[HEMO_HEART_P_E_MAX])
        return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_PARAMETER,
                           "heart parameter E_min = %s Pa/m^3 must be below E_max = %s Pa/m^3",
                           lumped_g(4, p[HEMO_HEART_P_E_MIN]).s,
                           lumped_g(4, p[HEMO_HEART_P_E_MAX]).s);
    double tau1 = p[HEMO_HEART_P_TAU1], tau2 = p[HEMO_HEART_P_TAU2];
    if (!(0.0 < tau1 && tau1 < 1.0) || !(0.0 < tau2 && tau2 < 1.0))
        return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_PARAMETER,
                           "heart parameters tau1, tau2 are fractions of the period, in (0, 1)");
    double v0 = p[HEMO_HEART_P_V0];
    if (!isfinite(v0) || v0 < 0.0)
        return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_PARAMETER,
                           "heart parameter V0 = %s must be >= 0", lumped_repr(v0).s);
    return HEMO_LUMPED_OK;
}

HEMO_API int hemo_heart_init(const double *p, double *s, char *msg, size_t msg_len) {
    int status = hemo_heart_check(p, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    for (int k = 0; k < HEMO_HEART_N_STATE; k++) s[k] = k >= HEMO_HEART_S_CACHE ? NAN : 0.0;
    s[HEMO_HEART_S_V_LV] = p[HEMO_HEART_P_V_LV0];
    return HEMO_LUMPED_OK;
}

HEMO_API double hemo_heart_activation(const double *p, double *s, double t) {
    return lumped_activation(t, p[HEMO_HEART_P_PERIOD], p[HEMO_HEART_P_M1], p[HEMO_HEART_P_M2],
                             p[HEMO_HEART_P_TAU1], p[HEMO_HEART_P_TAU2], s + HEMO_HEART_S_CACHE);
}

HEMO_API double hemo_heart_elastance(const double *p, double *s, double t) {
    double e_min = p[HEMO_HEART_P_E_MIN];
    return e_min + (p[HEMO_HEART_P_E_MAX] - e_min) * hemo_heart_activation(p, s, t);
}

HEMO_API void hemo_heart_outputs(const double *p, double *s, double p_ao, double *out) {
    double e = hemo_heart_activation(p, s, s[HEMO_HEART_S_T]);
    double e_min = p[HEMO_HEART_P_E_MIN];
    double elastance = e_min + (p[HEMO_HEART_P_E_MAX] - e_min) * e;
    double p_lv = elastance * (s[HEMO_HEART_S_V_LV] - p[HEMO_HEART_P_V0]);
    out[HEMO_HEART_OUT_P_LV] = p_lv;
    out[HEMO_HEART_OUT_ELASTANCE] = elastance;
    out[HEMO_HEART_OUT_ACTIVATION] = e;
    out[HEMO_HEART_OUT_OPEN] = p_lv > p_ao ? 1.0 : 0.0;
}

HEMO_API int hemo_heart_step(const double *p, double *s, double p_la, double q_ao, double h,
                             int64_t max_substeps, char *msg, size_t msg_len) {
    int status = lumped_check_step(h, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    if (!(isfinite(q_ao) && isfinite(p_la)))
        return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_INPUT,
                           "non-finite input: Q_ao = %s, P_la = %s", lumped_repr(q_ao).s,
                           lumped_repr(p_la).s);
    if (h == 0.0) return HEMO_LUMPED_OK;
    status = hemo_heart_check(p, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    int64_t n;
    status = lumped_substeps(h, p[HEMO_HEART_P_DT_MAX], max_substeps, &n, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    double dt = h / (double)n;
    double v0 = p[HEMO_HEART_P_V0], r_mv = p[HEMO_HEART_P_R_MV];
    double v = s[HEMO_HEART_S_V_LV], v_mv = 0.0, t0 = s[HEMO_HEART_S_T];
    for (int64_t k = 1; k <= n; k++) {
        double e = hemo_heart_elastance(p, s, t0 + (double)k * dt);
        double v_star = v - dt * q_ao;
        /* backward Euler with the valve open: v = v* + dt (P_la - e (v - V0)) / R_mv */
        double v_open = (v_star + dt * (p_la + e * v0) / r_mv) / (1.0 + dt * e / r_mv);
        if (p_la - e * (v_open - v0) > 0.0) {
            v_mv += v_open - v_star;
            v = v_open;
        } else {
            v = v_star;
        }
    }
    if (!isfinite(v))
        return lumped_fail(msg, msg_len, HEMO_LUMPED_NON_FINITE,
                           "left-ventricular volume became %s at t = %s s (Q_ao = %s m^3/s, "
                           "P_la = %s Pa)",
                           lumped_repr(v).s, lumped_g(6, t0 + h).s, lumped_repr(q_ao).s,
                           lumped_repr(p_la).s);
    if (v <= 0.0) /* checked before the state changes: a shorter step drains less (Q_ao h) */
        return lumped_fail(msg, msg_len, HEMO_LUMPED_STEP_TOO_LONG,
                           "left-ventricular volume became %s mL at t = %s s: the aortic outflow "
                           "Q_ao = %s m^3/s drained the ventricle within the step h = %s s. "
                           "Fix: check the coupling (Q_ao is the tree inlet's step-mean flow, "
                           "m^3/s), or retry with a shorter step",
                           lumped_g(4, v * 1e6).s, lumped_g(6, t0 + h).s, lumped_g(4, q_ao).s,
                           lumped_g(6, h).s);
    s[HEMO_HEART_S_V_LV] = v;
    s[HEMO_HEART_S_V_MV] += v_mv;
    s[HEMO_HEART_S_V_AO] += q_ao * h;
    s[HEMO_HEART_S_Q_MV] = v_mv / h;
    s[HEMO_HEART_S_T] = t0 + h;
    return HEMO_LUMPED_OK;
}

HEMO_API int hemo_lumped_check(const double *hp, double *hs, double p_la, const double *wp,
                               double p_out, int64_t cycles, int64_t n_per, double dt,
                               double *p_ao, double *v_lv, double *stroke_volume, char *msg,
                               size_t msg_len) {
    double ws[HEMO_WK_N_STATE], out[HEMO_HEART_N_OUT];
    int status = hemo_windkessel_init(wp, ws, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    double r_av = hp[HEMO_HEART_P_R_AV], r1 = wp[HEMO_WK_P_R1];
    double sv = 0.0;
    for (int64_t cycle = 0; cycle < cycles; cycle++) {
        double v_ao0 = hs[HEMO_HEART_S_V_AO];
        for (int64_t k = 0; k < n_per; k++) {
            hemo_heart_outputs(hp, hs, 0.0, out);
            double p_c = ws[HEMO_WK_S_P_C];
            double q = (out[HEMO_HEART_OUT_P_LV] - p_c) / (r_av + r1);
            q = q > 0.0 ? q : 0.0; /* Python's max(0.0, q) */
            p_ao[k] = p_c + r1 * q;
            v_lv[k] = hs[HEMO_HEART_S_V_LV];
            status = hemo_heart_step(hp, hs, p_la, q, dt, 0, msg, msg_len);
            if (status == HEMO_LUMPED_OK)
                status = hemo_windkessel_step(wp, ws, q, p_out, dt, msg, msg_len);
            if (status != HEMO_LUMPED_OK) return status;
        }
        sv = hs[HEMO_HEART_S_V_AO] - v_ao0;
    }
    *stroke_volume = sv;
    return HEMO_LUMPED_OK;
}
