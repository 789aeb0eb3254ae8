/* The method's pointwise formulas as functions of the library, for the Python side
 * (hemo_fmu.core) and the tests: the same code the time loop inlines. */
#include "internal.h"

HEMO_API double hemo_pressure(double A, double G, double A0m, double p0, double m) {
    return pressure(A, G, A0m, p0, m);
}
HEMO_API double hemo_area_from_pressure(double P, double G, double A0m, double p0, double m) {
    return area_from_pressure(P, G, A0m, p0, m);
}
HEMO_API double hemo_wave_speed(double A, double G, double rho, double m) {
    return wave_speed(A, G, rho, m);
}
HEMO_API double hemo_area_from_invariants(double w_out, double w_in, double G, double rho,
                                          double m) {
    return area_from_invariants(w_out, w_in, G, rho, m);
}
HEMO_API double hemo_pressure_flux(double A, double G, double rho, double m) {
    return pressure_flux(A, G, rho, m);
}
HEMO_API double hemo_outward_flow(double a, double w, double k, double m) {
    return outward_flow(a, w, k, m);
}
HEMO_API double hemo_area_for_outward_flow(double q_out, double w, double k, double a_guess,
                                           double m) {
    return area_for_outward_flow(q_out, w, k, a_guess, m);
}
HEMO_API double hemo_area_for_thevenin(double p_src, double R, double w, double k, double G,
                                       double A0m, double p0, double a_guess, double m) {
    return area_for_thevenin(p_src, R, w, k, G, A0m, p0, a_guess, m);
}
HEMO_API double hemo_waveform_value(const int64_t *wf_kind, const int64_t *wf_ptr,
                                    const double *wf_t, const double *wf_v, const double *wf_par,
                                    int64_t w, double t) {
    return waveform_at(wf_kind, wf_ptr, wf_t, wf_v, wf_par, w, t);
}
HEMO_API double hemo_faces_health(int64_t f0, int64_t n, const double *LAM, const double *SUB) {
    return faces_health(LAM, SUB, f0, n);
}
HEMO_API double hemo_viscous_pressure(double term, double k, double area, double dadt) {
    return viscous_pressure(term, k, area, dadt);
}

HEMO_API void hemo_openbf_viscous_step(int64_t n, const double *Cv, double dt, double dz,
                                       double *Q, double *scratch) {
    openbf_viscous_step(n, Cv, dt, dz, Q, scratch, scratch + n);
}
