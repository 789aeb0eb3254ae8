/* hemo-fmu's lumped (0D) models in C: the left heart, the 3-element Windkessel and the venous
 * return.  These are the one implementation of the models: the Python classes of
 * hemo_fmu.lumped (through ctypes, hemo_fmu/lumped/_core.py) and the native FMUs call them.
 *
 * Every function is pure over plain data, reentrant and thread-safe (no allocation, no
 * globals, no static mutable data): several FMU instances may step in parallel threads.
 *
 * - parameters: `const double *params`, HEMO_<MODEL>_P_* indices, SI units, the order of the
 *   fields of the Python dataclass (HeartParameters, WindkesselParameters,
 *   VenousReturnParameters); hemo_<model>_param_name(i) names index i;
 * - state: a flat `double *state` of HEMO_<MODEL>_N_STATE doubles, HEMO_<MODEL>_S_* indices
 *   (an FMU's get/set FMU-state is a memcpy of it; serialised as raw doubles).  The heart's
 *   and the venous return's state end in a cache of the activation's normalisation
 *   (HEMO_ACT_* offsets from HEMO_<MODEL>_S_CACHE): it is keyed by the shape parameters it
 *   was computed for and recomputed whenever they differ, so any value (NaN: empty, as
 *   hemo_<model>_init leaves it) is valid, and a function that takes the state non-const only
 *   to refresh the cache changes nothing else;
 * - inputs are arguments; outputs go to the state (step) or to `double *out`
 *   (HEMO_<MODEL>_OUT_* indices);
 * - a function that can fail returns a hemo_lumped_status and writes a one-line message into
 *   the caller's `msg` (at most msg_len bytes with the NUL; NULL or 0: no message;
 *   HEMO_LUMPED_MSG_LEN always holds it), in the wording of the Python package; on failure
 *   the state is left as it was (but for the cache). */
#ifndef HEMO_LUMPED_H
#define HEMO_LUMPED_H

#include <stddef.h>
#include <stdint.h>

#ifndef HEMO_API
#ifdef _WIN32
#define HEMO_API __declspec(dllexport)
#else
#define HEMO_API __attribute__((visibility("default")))
#endif
#endif

#define HEMO_LUMPED_MSG_LEN 512  /* a buffer that holds every message */

/* What a lumped function returns.  An FMU returns fmi2Discard for STEP_TOO_LONG (a held flow
 * drained a compartment within the step: a shorter step moves less) and fmi2Error for the
 * others.  The Python wrappers raise ValueError, StepTooLongError (STEP_TOO_LONG) and
 * OverflowError (OVERFLOW). */
typedef enum hemo_lumped_status {
    HEMO_LUMPED_OK = 0,
    HEMO_LUMPED_BAD_PARAMETER = 1,    /* a parameter outside its domain (the checks) */
    HEMO_LUMPED_BAD_INPUT = 2,        /* a negative or non-finite step, a non-finite input */
    HEMO_LUMPED_STEP_TOO_LONG = 3,    /* a compartment drained within the step (Discard) */
    HEMO_LUMPED_NON_FINITE = 4,       /* the step's result is not a finite number */
    HEMO_LUMPED_OVERFLOW = 5,         /* the exact sum of the inflows overflows */
    HEMO_LUMPED_TOO_MANY_SUBSTEPS = 6 /* the step needs more sub-steps than max_substeps */
} hemo_lumped_status;

/* ------------------------------------------------------------------ the activation
 * Double-Hill (Stergiopulos, Meister & Westerhof 1996) at x = t/T in [0, 1), tau1, tau2 in
 * units of T, un-normalised: g1/(1 + g1)/(1 + g2), g1 = (x/tau1)^m1, g2 = (x/tau2)^m2. */
HEMO_API double hemo_double_hill(double x, double m1, double m2, double tau1, double tau2);
/* the same at n points (x[k] -> out[k]) */
HEMO_API void hemo_double_hill_n(int64_t n, const double *x, double m1, double m2, double tau1,
                                 double tau2, double *out);
/* its maximum over [0, 1]: a grid of 20001 points, then 80 golden-section steps around the
 * grid's best point (the larger of the two) */
HEMO_API double hemo_double_hill_peak(double m1, double m2, double tau1, double tau2);

/* the activation cache at the end of the heart's and the venous return's state */
enum { HEMO_ACT_PEAK, HEMO_ACT_M1, HEMO_ACT_M2, HEMO_ACT_TAU1, HEMO_ACT_TAU2, HEMO_ACT_N };

/* ------------------------------------------------------------------ left heart
 * P_lv = E(t) (V_lv - V0), E(t) = E_min + (E_max - E_min) e(t mod T), e the double-Hill
 * normalised to peak 1; mitral valve Q_mv = max(0, (P_la - P_lv)/R_mv), backward Euler in
 * V_lv on ceil(h/dt_max) sub-steps; the aortic flow Q_ao (the tree's step-mean) removes
 * exactly Q_ao h. */
enum hemo_heart_param {
    HEMO_HEART_P_PERIOD, HEMO_HEART_P_E_MAX, HEMO_HEART_P_E_MIN, HEMO_HEART_P_V0,
    HEMO_HEART_P_M1, HEMO_HEART_P_M2, HEMO_HEART_P_TAU1, HEMO_HEART_P_TAU2,
    HEMO_HEART_P_R_MV, HEMO_HEART_P_R_AV, HEMO_HEART_P_P_LA_DEFAULT, HEMO_HEART_P_V_LV0,
    HEMO_HEART_P_DT_MAX, HEMO_HEART_N_PARAMS
};
enum hemo_heart_state {
    HEMO_HEART_S_T,     /* s */
    HEMO_HEART_S_V_LV,  /* m^3 */
    HEMO_HEART_S_V_MV,  /* m^3 through the mitral valve since the start */
    HEMO_HEART_S_V_AO,  /* m^3 ejected into the aorta since the start */
    HEMO_HEART_S_Q_MV,  /* m^3/s, step-mean mitral flow of the last step */
    HEMO_HEART_S_CACHE, /* HEMO_ACT_N doubles: the activation cache */
    HEMO_HEART_N_STATE = HEMO_HEART_S_CACHE + HEMO_ACT_N
};
enum hemo_heart_out {
    HEMO_HEART_OUT_P_LV,       /* Pa, = the Thevenin source P_src */
    HEMO_HEART_OUT_ELASTANCE,  /* Pa/m^3 */
    HEMO_HEART_OUT_ACTIVATION, /* e(t) in [0, 1] */
    HEMO_HEART_OUT_OPEN,       /* 1 when P_lv > P_ao, else 0 */
    HEMO_HEART_N_OUT
};
HEMO_API const char *hemo_heart_param_name(int i);  /* NULL outside 0 .. N - 1 */
HEMO_API const char *hemo_heart_state_name(int i);
/* the first parameter outside its domain (the checks of HeartParameters.check) */
HEMO_API int hemo_heart_check(const double *params, char *msg, size_t msg_len);
/* check, then the state at t = 0: V_lv = V_lv0, the integrals 0, the cache empty */
HEMO_API int hemo_heart_init(const double *params, double *state, char *msg, size_t msg_len);
/* advance over [t, t + h] with the inputs held: left-atrial pressure p_la [Pa], step-mean
 * aortic flow q_ao [m^3/s]; max_substeps > 0 refuses (before anything changes) a step of
 * more sub-steps, 0 sets no bound */
HEMO_API int hemo_heart_step(const double *params, double *state, double p_la, double q_ao,
                             double h, int64_t max_substeps, char *msg, size_t msg_len);
/* out[HEMO_HEART_N_OUT] at the state's time, p_ao the aortic-root pressure [Pa] */
HEMO_API void hemo_heart_outputs(const double *params, double *state, double p_ao, double *out);
/* e(t) and E(t) at any t (the state only for its cache) */
HEMO_API double hemo_heart_activation(const double *params, double *state, double t);
HEMO_API double hemo_heart_elastance(const double *params, double *state, double t);
/* The lumped check: heart + a 3-element Windkessel (wk_params, HEMO_WK_P_*) run together at
 * dt, both explicit, the aortic flow the diode Q = max(0, (P_lv - P_C)/(R_av + R1)) and
 * P_ao = P_C + R1 Q; `cycles` cycles of n_per steps from the heart's state (advanced in
 * place) and the Windkessel at P_C0.  The last cycle's P_ao and V_lv before each step go to
 * p_ao[n_per], v_lv[n_per], its ejected volume to *stroke_volume. */
HEMO_API int hemo_lumped_check(const double *heart_params, double *heart_state, double p_la,
                               const double *wk_params, double p_out, int64_t cycles,
                               int64_t n_per, double dt, double *p_ao, double *v_lv,
                               double *stroke_volume, char *msg, size_t msg_len);

/* ------------------------------------------------------------------ 3-element Windkessel
 * C dP_C/dt = Q - (P_C - P_out)/R2 solved exactly over the step with Q, P_out held (the
 * core's relaxed_capacitor_pressure), venous outflow volume Q h - C (P_C(t+h) - P_C(t)). */
enum hemo_windkessel_param {
    HEMO_WK_P_R1, HEMO_WK_P_R2, HEMO_WK_P_C, HEMO_WK_P_P_C0, HEMO_WK_N_PARAMS
};
enum hemo_windkessel_state {
    HEMO_WK_S_T, HEMO_WK_S_P_C, /* Pa */
    HEMO_WK_S_V_IN,             /* m^3 received since the start */
    HEMO_WK_S_V_VEN,            /* m^3 passed to the venous side since the start */
    HEMO_WK_S_Q_VEN,            /* m^3/s, step-mean venous outflow of the last step */
    HEMO_WK_N_STATE
};
enum hemo_windkessel_out {
    HEMO_WK_OUT_P_IN,          /* P_C + R1 Q [Pa] */
    HEMO_WK_OUT_STORED_VOLUME, /* C (P_C - P_out) [m^3] */
    HEMO_WK_N_OUT
};
HEMO_API const char *hemo_windkessel_param_name(int i);
HEMO_API const char *hemo_windkessel_state_name(int i);
HEMO_API int hemo_windkessel_check(const double *params, char *msg, size_t msg_len);
HEMO_API int hemo_windkessel_init(const double *params, double *state, char *msg,
                                  size_t msg_len);
/* q: step-mean inflow [m^3/s], p_out: venous pressure [Pa]; O(1), so no sub-step bound */
HEMO_API int hemo_windkessel_step(const double *params, double *state, double q, double p_out,
                                  double h, char *msg, size_t msg_len);
HEMO_API void hemo_windkessel_outputs(const double *params, const double *state, double q,
                                      double p_out, double *out);

/* ------------------------------------------------------------------ venous return
 * Systemic veins -> tricuspid -> right ventricle (time-varying elastance with an exponential
 * end-diastolic relation, the heart's double-Hill) -> pulmonary valve -> pulmonary arteries
 * -> R_pul -> pulmonary veins + left atrium; Heun on ceil(h/dt_max) sub-steps with the inflows
 * (their exact sum, as Python's math.fsum) and the mitral draw held. */
enum hemo_venous_return_param {
    HEMO_VR_P_E_SV, HEMO_VR_P_R_TC, HEMO_VR_P_E_ES_RV, HEMO_VR_P_P0_RV, HEMO_VR_P_LAMBDA_RV,
    HEMO_VR_P_R_PV, HEMO_VR_P_E_PA, HEMO_VR_P_R_PUL, HEMO_VR_P_E_PU, HEMO_VR_P_PERIOD,
    HEMO_VR_P_M1, HEMO_VR_P_M2, HEMO_VR_P_TAU1, HEMO_VR_P_TAU2, HEMO_VR_P_P_SV0,
    HEMO_VR_P_P_RV0, HEMO_VR_P_P_PA0, HEMO_VR_P_P_PU0, HEMO_VR_P_DT_MAX, HEMO_VR_N_PARAMS
};
enum hemo_venous_return_state {
    HEMO_VR_S_T, HEMO_VR_S_V_SV, HEMO_VR_S_V_RV, HEMO_VR_S_V_PA, HEMO_VR_S_V_PU, /* m^3 */
    HEMO_VR_S_V_IN,  /* m^3 received from the Windkessels since the start */
    HEMO_VR_S_V_OUT, /* m^3 given to the left ventricle since the start */
    HEMO_VR_S_Q_TC, HEMO_VR_S_Q_PV, HEMO_VR_S_Q_PUL, /* step means of the last step [m^3/s] */
    HEMO_VR_S_CACHE, /* HEMO_ACT_N doubles: the activation cache */
    HEMO_VR_N_STATE = HEMO_VR_S_CACHE + HEMO_ACT_N
};
enum hemo_venous_return_out {
    HEMO_VR_OUT_P_SV, HEMO_VR_OUT_P_LA, HEMO_VR_OUT_P_PA, HEMO_VR_OUT_P_RV, /* Pa */
    HEMO_VR_OUT_TOTAL_VOLUME, /* m^3 in the four compartments */
    HEMO_VR_OUT_ACTIVATION,
    HEMO_VR_N_OUT
};
HEMO_API const char *hemo_venous_return_param_name(int i);
HEMO_API const char *hemo_venous_return_state_name(int i);
HEMO_API int hemo_venous_return_check(const double *params, char *msg, size_t msg_len);
/* the compartments' volumes at the initial pressures, RV relaxed: out[4] = V_sv, V_rv,
 * V_pa, V_pu */
HEMO_API void hemo_venous_return_initial_volumes(const double *params, double *out);
HEMO_API int hemo_venous_return_init(const double *params, double *state, char *msg,
                                     size_t msg_len);
/* q_in[n_in]: step-mean venous inflows, q_mv: the heart's step-mean mitral flow [m^3/s] */
HEMO_API int hemo_venous_return_step(const double *params, double *state, const double *q_in,
                                     int64_t n_in, double q_mv, double h,
                                     int64_t max_substeps, char *msg, size_t msg_len);
HEMO_API void hemo_venous_return_outputs(const double *params, double *state, double *out);
/* P_rv = e E_es V + (1 - e) P0 (exp(min(lambda V, 700)) - 1) at the (stressed) volume V and
 * activation e */
HEMO_API double hemo_venous_return_rv_pressure(const double *params, double V, double e);
HEMO_API double hemo_venous_return_activation(const double *params, double *state, double t);

#endif
