/* Waveforms: the prescribed flows and pressures of the ports over time. */
#include "internal.h"

/* Waveform w at time t: a periodic table (linear between its points), the review's
 * half-sine pulse Q_c sin(2 pi t / T_c) H(T_c/2 - t), or a constant; times the scale. */
double waveform_at(const int64_t *wf_kind, const int64_t *wf_ptr, const double *wf_t,
                   const double *wf_v, const double *wf_par, int64_t w, double t) {
    int64_t kind = wf_kind[w];
    const double *par = wf_par + w * N_WF_PAR;
    double period = par[WP_PERIOD];
    double scale = par[WP_SCALE];
    if (period > 0.0) t = t - period * floor(t / period);
    if (kind == WF_TABLE) {
        const double *wt = wf_t, *wv = wf_v;
        int64_t lo = wf_ptr[w];
        int64_t hi = wf_ptr[w + 1] - 1;
        if (t <= wt[lo]) return scale * wv[lo];
        if (t >= wt[hi]) return scale * wv[hi];
        while (hi - lo > 1) {
            int64_t mid = (lo + hi) / 2;
            if (wt[mid] <= t) lo = mid;
            else hi = mid;
        }
        double theta = (t - wt[lo]) / (wt[hi] - wt[lo]);
        return scale * ((1.0 - theta) * wv[lo] + theta * wv[hi]);
    }
    if (kind == WF_HALF_SINE) {
        double duration = par[WP_DURATION];
        if (t < 0.5 * duration)
            return scale * par[WP_AMPLITUDE] * sin(2.0 * HEMO_PI * t / duration);
        return 0.0;
    }
    return scale * par[WP_AMPLITUDE];
}

double waveform_value(const hemo_arrays *a, int64_t w, double t) {
    return waveform_at(a->wf_kind, a->wf_ptr, a->wf_t, a->wf_v, a->wf_par, w, t);
}
