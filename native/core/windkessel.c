/* The 3-element (RCR) Windkessel as a unit of its own (hemo_lumped.h; the model:
 * src/hemo_fmu/lumped/windkessel.py).  Inflow Q -> R1 -> node P_C (C to P_out) -> R2 -> P_out:
 *
 *   C dP_C/dt = Q - (P_C - P_out)/R2,   P_in = P_C + R1 Q
 *
 * With Q and P_out held over the step, P_C is the exact solution (the tree's Windkessel ports
 * use the same relaxed_capacitor_pressure), and the venous outflow volume is the exact
 * balance Q h - C (P_C(t+h) - P_C(t)): tree + Windkessel + venous side conserve volume to
 * round-off. */
#include <math.h>

#include "lumped_internal.h"

static const char *const WK_PARAM_NAMES[HEMO_WK_N_PARAMS] = {"R1", "R2", "C", "P_C0"};
static const char *const WK_STATE_NAMES[HEMO_WK_N_STATE] = {"t", "P_C", "V_in", "V_ven",
                                                            "Q_ven"};

HEMO_API const char *hemo_windkessel_param_name(int i) {
    return i >= 0 && i < HEMO_WK_N_PARAMS ? WK_PARAM_NAMES[i] : NULL;
}

HEMO_API const char *hemo_windkessel_state_name(int i) {
    return i >= 0 && i < HEMO_WK_N_STATE ? WK_STATE_NAMES[i] : NULL;
}

HEMO_API int hemo_windkessel_check(const double *p, char *msg, size_t msg_len) {
    static const int positive[] = {HEMO_WK_P_R2, HEMO_WK_P_C};
    for (size_t k = 0; k < sizeof positive / sizeof positive[0]; k++) {
        double v = p[positive[k]];
        if (!(isfinite(v) && v > 0.0))
            return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_PARAMETER,
                               "Windkessel parameter %s = %s must be a positive finite number",
                               WK_PARAM_NAMES[positive[k]], lumped_repr(v).s);
    }
    double r1 = p[HEMO_WK_P_R1];
    if (!(isfinite(r1) && r1 >= 0.0))
        return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_PARAMETER,
                           "Windkessel parameter R1 = %s must be >= 0", lumped_repr(r1).s);
    if (!isfinite(p[HEMO_WK_P_P_C0]))
        return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_PARAMETER,
                           "Windkessel parameter P_C0 = %s must be finite",
                           lumped_repr(p[HEMO_WK_P_P_C0]).s);
    return HEMO_LUMPED_OK;
}

HEMO_API int hemo_windkessel_init(const double *p, double *s, char *msg, size_t msg_len) {
    int status = hemo_windkessel_check(p, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    for (int k = 0; k < HEMO_WK_N_STATE; k++) s[k] = 0.0;
    s[HEMO_WK_S_P_C] = p[HEMO_WK_P_P_C0];
    return HEMO_LUMPED_OK;
}

HEMO_API int hemo_windkessel_step(const double *p, double *s, double q, double p_out, double h,
                                  char *msg, size_t msg_len) {
    int status = lumped_check_step(h, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    if (!(isfinite(q) && isfinite(p_out)))
        return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_INPUT,
                           "non-finite input: Q = %s, P_out = %s", lumped_repr(q).s,
                           lumped_repr(p_out).s);
    if (h == 0.0) return HEMO_LUMPED_OK;
    status = hemo_windkessel_check(p, msg, msg_len);
    if (status != HEMO_LUMPED_OK) return status;
    double C = p[HEMO_WK_P_C], p_old = s[HEMO_WK_S_P_C];
    double p_new = relaxed_capacitor_pressure(p_old, q, h, p[HEMO_WK_P_R2], C, p_out);
    double v_ven = q * h - C * (p_new - p_old);
    s[HEMO_WK_S_P_C] = p_new;
    s[HEMO_WK_S_V_IN] += q * h;
    s[HEMO_WK_S_V_VEN] += v_ven;
    s[HEMO_WK_S_Q_VEN] = v_ven / h;
    s[HEMO_WK_S_T] += h;
    return HEMO_LUMPED_OK;
}

HEMO_API void hemo_windkessel_outputs(const double *p, const double *s, double q, double p_out,
                                      double *out) {
    out[HEMO_WK_OUT_P_IN] = s[HEMO_WK_S_P_C] + p[HEMO_WK_P_R1] * q;
    out[HEMO_WK_OUT_STORED_VOLUME] = p[HEMO_WK_P_C] * (s[HEMO_WK_S_P_C] - p_out);
}
