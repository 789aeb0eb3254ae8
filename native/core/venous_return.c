/* The venous and pulmonary return (hemo_lumped.h; the model, its sources and its deviations
 * from them: src/hemo_fmu/lumped/venous_return.py):
 *
 *   inflows -> [systemic veins] -R_tc, tricuspid-> [right ventricle] -R_pv, pulmonary valve->
 *   [pulmonary arteries] -R_pul-> [pulmonary veins + left atrium] -> Q_mv (the heart's)
 *
 * Chambers P = E V (stressed volumes); the right ventricle
 * P_rv = e(t) E_es V + (1 - e(t)) P0 (exp(lambda V) - 1) with the heart's double-Hill e(t);
 * valves ideal diodes with a resistance.  Heun's method on sub-steps of at most dt_max with
 * the inputs held; every flow moves volume from one chamber to the next in both stages, so
 * the unit's volume changes by exactly (sum Q_in - Q_mv) h up to round-off. */
#include <math.h>

#include "lumped_internal.h"

static const char *const VR_PARAM_NAMES[HEMO_VR_N_PARAMS] = {
    "E_sv", "R_tc", "E_es_rv", "P0_rv", "lambda_rv", "R_pv", "E_pa", "R_pul", "E_pu",
    "period", "m1", "m2", "tau1", "tau2", "P_sv0", "P_rv0", "P_pa0", "P_pu0", "dt_max"};
static const char *const VR_STATE_NAMES[HEMO_VR_N_STATE] = {
    "t", "V_sv", "V_rv", "V_pa", "V_pu", "V_in", "V_out", "Q_tc", "Q_pv", "Q_pul",
    "activation_peak", "peak_m1", "peak_m2", "peak_tau1", "peak_tau2"};

HEMO_API const char *hemo_venous_return_param_name(int i) {
    return i >= 0 && i < HEMO_VR_N_PARAMS ? VR_PARAM_NAMES[i] : NULL;
}

HEMO_API const char *hemo_venous_return_state_name(int i) {
    return i >= 0 && i < HEMO_VR_N_STATE ? VR_STATE_NAMES[i] : NULL;
}

static int initial_pressure(int i) {
    return i == HEMO_VR_P_P_SV0 || i == HEMO_VR_P_P_RV0 || i == HEMO_VR_P_P_PA0 ||
           i == HEMO_VR_P_P_PU0;
}

HEMO_API int hemo_venous_return_check(const double *p, char *msg, size_t msg_len) {
    for (int i = 0; i < HEMO_VR_N_PARAMS; i++)
        if (!isfinite(p[i]))
            return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_PARAMETER,
                               "venous-return parameter %s = %s must be finite",
                               VR_PARAM_NAMES[i], lumped_repr(p[i]).s);
    for (int i = 0; i < HEMO_VR_N_PARAMS; i++)
        if (!initial_pressure(i) && p[i] <= 0.0)
            return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_PARAMETER,
                               "venous-return parameter %s = %s must be > 0", VR_PARAM_NAMES[i],
                               lumped_repr(p[i]).s);
    for (int i = 0; i < HEMO_VR_N_PARAMS; i++)
        if (initial_pressure(i) && p[i] < 0.0)
            return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_PARAMETER,
                               "venous-return parameter %s = %s must be >= 0", VR_PARAM_NAMES[i],
                               lumped_repr(p[i]).s);
    return HEMO_LUMPED_OK;
}

HEMO_API void hemo_venous_return_initial_volumes(const double *p, double *out) {
    out[0] = p[HEMO_VR_P_P_SV0] / p[HEMO_VR_P_E_SV];
    out[1] = log1p(p[HEMO_VR_P_P_RV0] / p[HEMO_VR_P_P0_RV]) / p[HEMO_VR_P_LAMBDA_RV];
    out[2] = p[HEMO_VR_P_P_PA0] / p[HEMO_VR_P_E_PA];
    out[3] = p[HEMO_VR_P_P_PU0] / p[HEMO_VR_P_E_PU];
}

HEMO_API int hemo_venous_return_init(const double *p, double *s, char *msg, size_t msg_len) {
    int status = hemo_venous_return_check(p, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    for (int k = 0; k < HEMO_VR_N_STATE; k++) s[k] = k >= HEMO_VR_S_CACHE ? NAN : 0.0;
    hemo_venous_return_initial_volumes(p, s + HEMO_VR_S_V_SV);
    return HEMO_LUMPED_OK;
}

HEMO_API double hemo_venous_return_activation(const double *p, double *s, double t) {
    return lumped_activation(t, p[HEMO_VR_P_PERIOD], p[HEMO_VR_P_M1], p[HEMO_VR_P_M2],
                             p[HEMO_VR_P_TAU1], p[HEMO_VR_P_TAU2], s + HEMO_VR_S_CACHE);
}

HEMO_API double hemo_venous_return_rv_pressure(const double *p, double V, double e) {
    double x = p[HEMO_VR_P_LAMBDA_RV] * V;
    double passive = p[HEMO_VR_P_P0_RV] * expm1(700.0 < x ? 700.0 : x); /* min(x, 700) */
    return e * p[HEMO_VR_P_E_ES_RV] * V + (1.0 - e) * passive;
}

/* the three flows (tricuspid, pulmonary valve, pulmonary) at volumes v[4] and activation e */
static void venous_flows(const double *p, const double *v, double e, double *q) {
    double P_sv = p[HEMO_VR_P_E_SV] * v[0];
    double P_rv = hemo_venous_return_rv_pressure(p, v[1], e);
    double P_pa = p[HEMO_VR_P_E_PA] * v[2];
    double P_pu = p[HEMO_VR_P_E_PU] * v[3];
    double q_tc = (P_sv - P_rv) / p[HEMO_VR_P_R_TC];
    double q_pv = (P_rv - P_pa) / p[HEMO_VR_P_R_PV];
    q[0] = q_tc > 0.0 ? q_tc : 0.0;
    q[1] = q_pv > 0.0 ? q_pv : 0.0;
    q[2] = (P_pa - P_pu) / p[HEMO_VR_P_R_PUL];
}

HEMO_API void hemo_venous_return_outputs(const double *p, double *s, double *out) {
    double e = hemo_venous_return_activation(p, s, s[HEMO_VR_S_T]);
    out[HEMO_VR_OUT_P_SV] = p[HEMO_VR_P_E_SV] * s[HEMO_VR_S_V_SV];
    out[HEMO_VR_OUT_P_LA] = p[HEMO_VR_P_E_PU] * s[HEMO_VR_S_V_PU];
    out[HEMO_VR_OUT_P_PA] = p[HEMO_VR_P_E_PA] * s[HEMO_VR_S_V_PA];
    out[HEMO_VR_OUT_P_RV] = hemo_venous_return_rv_pressure(p, s[HEMO_VR_S_V_RV], e);
    out[HEMO_VR_OUT_TOTAL_VOLUME] =
        s[HEMO_VR_S_V_SV] + s[HEMO_VR_S_V_RV] + s[HEMO_VR_S_V_PA] + s[HEMO_VR_S_V_PU];
    out[HEMO_VR_OUT_ACTIVATION] = e;
}

HEMO_API int hemo_venous_return_step(const double *p, double *s, const double *q_in_each,
                                     int64_t n_in, double q_mv, double h, int64_t max_substeps,
                                     char *msg, size_t msg_len) {
    int status = lumped_check_step(h, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    double q_in;
    status = lumped_fsum(q_in_each, n_in, &q_in, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    if (!(isfinite(q_in) && isfinite(q_mv)))
        return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_INPUT,
                           "non-finite input: sum Q_in = %s, Q_mv = %s", lumped_repr(q_in).s,
                           lumped_repr(q_mv).s);
    if (h == 0.0) return HEMO_LUMPED_OK;
    status = hemo_venous_return_check(p, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    int64_t n;
    status = lumped_substeps(h, p[HEMO_VR_P_DT_MAX], max_substeps, &n, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    double dt = h / (double)n;
    double v[4] = {s[HEMO_VR_S_V_SV], s[HEMO_VR_S_V_RV], s[HEMO_VR_S_V_PA], s[HEMO_VR_S_V_PU]};
    double t0 = s[HEMO_VR_S_T];
    double v_tc = 0.0, v_pv = 0.0, v_pul = 0.0;
    for (int64_t k = 0; k < n; k++) {
        double ta = t0 + (double)k * dt;
        double q1[3], q2[3];
        venous_flows(p, v, hemo_venous_return_activation(p, s, ta), q1);
        /* predictor (Euler), corrector (trapezoid): the same flows move volume between
         * neighbours in both stages, so the sum changes by (q_in - q_mv) dt exactly */
        double pred[4] = {v[0] + dt * (q_in - q1[0]), v[1] + dt * (q1[0] - q1[1]),
                          v[2] + dt * (q1[1] - q1[2]), v[3] + dt * (q1[2] - q_mv)};
        venous_flows(p, pred, hemo_venous_return_activation(p, s, ta + dt), q2);
        double qa = 0.5 * (q1[0] + q2[0]), qb = 0.5 * (q1[1] + q2[1]),
               qc = 0.5 * (q1[2] + q2[2]);
        v[0] += dt * (q_in - qa);
        v[1] += dt * (qa - qb);
        v[2] += dt * (qb - qc);
        v[3] += dt * (qc - q_mv);
        v_tc += dt * qa;
        v_pv += dt * qb;
        v_pul += dt * qc;
    }
    double t1 = t0 + h;
    static const char *const names[4] = {"systemic veins", "right ventricle",
                                         "pulmonary arteries", "pulmonary veins"};
    for (int c = 0; c < 4; c++) {
        if (isfinite(v[c]) && v[c] >= 0.0) continue;
        /* a finite negative volume: the held flows moved more than the compartment holds,
         * and a shorter step moves less; a non-finite one is no step's fault */
        return lumped_fail(msg, msg_len,
                           isfinite(v[c]) ? HEMO_LUMPED_STEP_TOO_LONG : HEMO_LUMPED_NON_FINITE,
                           "the %s' volume became %s mL at t = %s s (sum Q_in = %s, Q_mv = %s "
                           "m^3/s). Fix: check the coupling (step-mean flows in m^3/s) and the "
                           "initial pressures",
                           names[c], lumped_g(4, v[c] * 1e6).s, lumped_g(6, t1).s,
                           lumped_g(4, q_in).s, lumped_g(4, q_mv).s);
    }
    s[HEMO_VR_S_V_SV] = v[0];
    s[HEMO_VR_S_V_RV] = v[1];
    s[HEMO_VR_S_V_PA] = v[2];
    s[HEMO_VR_S_V_PU] = v[3];
    s[HEMO_VR_S_V_IN] += q_in * h;
    s[HEMO_VR_S_V_OUT] += q_mv * h;
    s[HEMO_VR_S_Q_TC] = v_tc / h;
    s[HEMO_VR_S_Q_PV] = v_pv / h;
    s[HEMO_VR_S_Q_PUL] = v_pul / h;
    s[HEMO_VR_S_T] = t1;
    return HEMO_LUMPED_OK;
}
