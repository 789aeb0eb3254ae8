/* Reconstruction and fluxes: minmod slopes of (A - A0, Q), the Rusanov flux of each face,
 * the faces' health (NaN, collapsed or supersonic states), and the time step they allow.
 *
 * Layout: vessel v owns cells vstart[v] .. vstart[v]+vn[v]-1, faces vstart[v]+v ..
 * vstart[v]+v+vn[v], ends 2v (proximal) and 2v+1 (distal).  Well-balancing for tapered
 * vessels: the area is reconstructed as the deviation A - A0 added to the face's A0. */
#include "internal.h"

/* minmod(a, b): the smaller in magnitude when both have one sign, else 0 */
static inline double minmod(double a, double b) {
    double m = py_min(fabs(a), fabs(b));
    return a * b > 0.0 ? copysign(m, a) : 0.0;
}

/* minmod slopes (as differences per cell) of d = A - A0 and Q in one vessel; the boundary
 * state sits half a cell from the end cell, so its difference counts twice.  (A vessel of
 * one cell takes both boundary differences.) */
static inline void slopes_loop(const double *restrict A, const double *restrict Q,
                               const double *restrict a0_c, double *restrict dev,
                               double *restrict slopeA, double *restrict slopeQ, double dB0,
                               double qB0, double dB1, double qB1, int64_t st, int64_t n) {
    for (int64_t i = st; i < st + n; i++) dev[i] = A[i] - a0_c[i];
    int64_t last = st + n - 1;
    if (n == 1) {
        slopeA[st] = minmod(2.0 * (dev[st] - dB0), 2.0 * (dB1 - dev[st]));
        slopeQ[st] = minmod(2.0 * (Q[st] - qB0), 2.0 * (qB1 - Q[st]));
        return;
    }
    slopeA[st] = minmod(2.0 * (dev[st] - dB0), dev[st + 1] - dev[st]);
    slopeQ[st] = minmod(2.0 * (Q[st] - qB0), Q[st + 1] - Q[st]);
    for (int64_t i = st + 1; i < last; i++) {
        slopeA[i] = minmod(dev[i] - dev[i - 1], dev[i + 1] - dev[i]);
        slopeQ[i] = minmod(Q[i] - Q[i - 1], Q[i + 1] - Q[i]);
    }
    slopeA[last] = minmod(dev[last] - dev[last - 1], 2.0 * (dB1 - dev[last]));
    slopeQ[last] = minmod(Q[last] - Q[last - 1], 2.0 * (qB1 - Q[last]));
}

static inline void limited_slopes(hemo_sim *s, const double *UbA, const double *UbQ,
                                  int64_t st, int64_t n, int64_t f0, int64_t e0) {
    const hemo_arrays *a = &s->a;
    const double *a0_f = ROW(a->fp, F_A0, a->n_faces);
    slopes_loop(a->A, a->Q, ROW(a->cp, C_A0, a->n_cells), s->dev, s->slopeA, s->slopeQ,
                UbA[e0] - a0_f[f0], UbQ[e0], UbA[e0 + 1] - a0_f[f0 + n], UbQ[e0 + 1], st, n);
}

/* The Rusanov flux (fa, fq) of one face, its spectral radius max(|u| + c) and subsonic
 * margin min(c - |u|), for the face's tube law (G = beta, exponent m). */
typedef struct { double fa, fq, lam, margin; } face_flux;

static inline face_flux rusanov_face(double aL, double qL, double aR, double qR, double beta,
                                     double rho, double m) {
    double sL = area_power(aL, m), sR = area_power(aR, m);
    double k = beta * (0.5 / rho);
    double cL = sqrt(k * sL), cR = sqrt(k * sR);
    double uL = qL / aL, uR = qR / aR;
    face_flux r;
    r.lam = py_max(fabs(uL) + cL, fabs(uR) + cR);
    r.margin = py_min(cL - fabs(uL), cR - fabs(uR));
    r.fa = 0.5 * (qL + qR) - 0.5 * r.lam * (aR - aL);
    double third_rho = 1.0 / (2.0 * (m + 1.0) * rho);  /* 1 / (3 rho) for the elastic law */
    r.fq = 0.5 * (qL * uL + beta * aL * sL * third_rho + qR * uR + beta * aR * sR * third_rho)
        - 0.5 * r.lam * (qR - qL);
    return r;
}

/* The faces' health, reduced over their bit patterns: for doubles of sign 0 the integer
 * order is the floating-point order, and a negative, zero or NaN value falls outside
 * 0 < bits <= the bits of +inf; integer reductions need no no-NaN promise. */
#define INF_BITS INT64_C(0x7FF0000000000000)
typedef struct { int64_t lam_hi, lo, sub_hi; } health;

static inline int64_t bits_of(double x) {
    int64_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

static inline double double_of(int64_t b) {
    double x;
    memcpy(&x, &b, sizeof x);
    return x;
}

static inline void health_add(health *h, int64_t b, int64_t sb) {
    h->lam_hi = b > h->lam_hi ? b : h->lam_hi;
    int64_t m = sb < b ? sb : b;
    h->lo = m < h->lo ? m : h->lo;
    h->sub_hi = sb > h->sub_hi ? sb : h->sub_hi;
}

/* the largest spectral radius, or -1 if a face state was NaN, collapsed or supersonic */
static inline double health_value(int64_t n, health h) {
    if (n > 1 && !(h.lo > 0 && h.lam_hi <= INF_BITS && h.sub_hi <= INF_BITS)) return -1.0;
    return double_of(h.lam_hi);
}

/* The Rusanov flux of every interior face of one vessel from its reconstructed states
 * (hA, hQ: Hancock's half-step changes, or NULL), with each face's spectral radius and
 * subsonic margin in LAM, SUB.  Plain arrays that share no memory (restrict): the loop
 * vectorises. */
static inline void interior_face_loop(const double *restrict Q, const double *restrict dev,
                                      const double *restrict slopeA,
                                      const double *restrict slopeQ, const double *restrict hA,
                                      const double *restrict hQ, const double *restrict beta_f,
                                      const double *restrict a0_f, double *restrict FA,
                                      double *restrict FQ, double *restrict LAM,
                                      double *restrict SUB, int64_t st, int64_t n, int64_t f0,
                                      double rho, double m) {
    for (int64_t j = 0; j < n - 1; j++) {
        int64_t iL = st + j, iR = iL + 1, f = f0 + j + 1;
        double a0 = a0_f[f];
        double aL = a0 + dev[iL] + 0.5 * slopeA[iL], qL = Q[iL] + 0.5 * slopeQ[iL];
        double aR = a0 + dev[iR] - 0.5 * slopeA[iR], qR = Q[iR] - 0.5 * slopeQ[iR];
        if (hA) {
            aL += hA[iL];
            qL += hQ[iL];
            aR += hA[iR];
            qR += hQ[iR];
        }
        face_flux r = rusanov_face(aL, qL, aR, qR, beta_f[f], rho, m);
        FA[f] = r.fa;
        FQ[f] = r.fq;
        LAM[f] = r.lam;
        SUB[f] = r.margin;
    }
}

/* the faces' health from LAM, SUB (see health_add) */
double faces_health(const double *restrict LAM, const double *restrict SUB,
                                  int64_t f0, int64_t n) {
    health h = {0, INF_BITS, 0};
    for (int64_t f = f0 + 1; f < f0 + n; f++) health_add(&h, bits_of(LAM[f]), bits_of(SUB[f]));
    return health_value(n, h);
}

static inline double interior_fluxes(hemo_sim *s, int64_t st, int64_t n, int64_t f0,
                                     const double *hA, const double *hQ, double m) {
    const hemo_arrays *a = &s->a;
    interior_face_loop(a->Q, s->dev, s->slopeA, s->slopeQ, hA, hQ,
                       ROW(a->fp, F_BETA, a->n_faces), ROW(a->fp, F_A0, a->n_faces), s->FA,
                       s->FQ, s->LAM, s->SUB, st, n, f0, s->rho, m);
    return faces_health(s->LAM, s->SUB, f0, n);
}

/* the reconstruction's edge states are (a0 + dev +- slope/2) + h: the sum in this order */
double hancock_interior_fluxes(hemo_sim *s, int64_t st, int64_t n, int64_t f0, double m) {
    if (m == 0.5) return interior_fluxes(s, st, n, f0, s->hA, s->hQ, 0.5);
    return interior_fluxes(s, st, n, f0, s->hA, s->hQ, m);
}

/* Limited slopes, then the face fluxes of vessel v (boundary faces: the physical flux of
 * the boundary state); returns its largest face speed, or -1 when unhealthy. */
double vessel_fluxes(hemo_sim *s, int64_t v) {
    const hemo_arrays *a = &s->a;
    int64_t st = a->vstart[v], n = a->vn[v], f0 = st + v, e0 = 2 * v;
    const double *beta_f = ROW(a->fp, F_BETA, a->n_faces);
    limited_slopes(s, a->UbA, a->UbQ, st, n, f0, e0);
    double m = ROW(a->cp, C_M, a->n_cells)[st];
    double rho = s->rho;
    s->FA[f0] = a->UbQ[e0];
    s->FQ[f0] = momentum_flux(a->UbA[e0], a->UbQ[e0], beta_f[f0], rho, m);
    s->FA[f0 + n] = a->UbQ[e0 + 1];
    s->FQ[f0 + n] = momentum_flux(a->UbA[e0 + 1], a->UbQ[e0 + 1], beta_f[f0 + n], rho, m);
    if (m == 0.5) return interior_fluxes(s, st, n, f0, NULL, NULL, 0.5);
    return interior_fluxes(s, st, n, f0, NULL, NULL, m);
}

/* Hancock's slopes use the boundary states at t (kept in UbA_old, UbQ_old). */
void hancock_slopes(hemo_sim *s, int64_t v) {
    const hemo_arrays *a = &s->a;
    int64_t st = a->vstart[v];
    limited_slopes(s, s->UbA_old, s->UbQ_old, st, a->vn[v], st + v, 2 * v);
}

/* After a failed health check: the first cell that is non-finite, collapsed or supersonic. */
static void locate_bad_cell(const hemo_sim *s, int64_t *info) {
    const hemo_arrays *a = &s->a;
    int64_t nc = a->n_cells;
    for (int64_t i = 0; i < nc; i++) {
        double ai = a->A[i];
        if (!(ai > 0.0) || !isfinite(a->Q[i]) || !isfinite(ai)) {
            info[0] = i;
            info[1] = ERR_NONFINITE;
            return;
        }
    }
    for (int64_t i = 0; i < nc; i++) {
        if (fabs(a->Q[i] / a->A[i])
            >= wave_speed(a->A[i], ROW(a->cp, C_BETA, nc)[i], s->rho, ROW(a->cp, C_M, nc)[i])) {
            info[0] = i;
            info[1] = ERR_SUPERSONIC;
            return;
        }
    }
    info[0] = 0;
    info[1] = ERR_SUPERSONIC;  /* a reconstructed face state failed although no cell did */
}

/* cfl times the smallest dz / lam over the vessels (a vessel without interior faces sets
 * no limit), or 0 with info naming the cell when a vessel was unhealthy. */
double flux_time_step(hemo_sim *s, double cfl, int64_t *info) {
    const hemo_arrays *a = &s->a;
    double dt_min = 1e300;
    info[1] = OK;
    for (int64_t v = 0; v < a->n_vessels; v++) {
        if (s->lam_v[v] < 0.0) {
            locate_bad_cell(s, info);
            return 0.0;
        }
        double dt_v = ROW(a->cp, C_DZ, a->n_cells)[a->vstart[v]] / s->lam_v[v];
        if (dt_v < dt_min) dt_min = dt_v;
    }
    return cfl * dt_min;
}

/* max(|u| + c) over one vessel's cells and its two boundary states */
static inline double speed_max(const hemo_sim *s, int64_t st, int64_t n, int64_t e0, double m) {
    const hemo_arrays *a = &s->a;
    const double *beta = ROW(a->cp, C_BETA, a->n_cells);
    double lam = 0.0;
    for (int64_t i = st; i < st + n; i++) {
        double sp = fabs(a->Q[i] / a->A[i]) + wave_speed(a->A[i], beta[i], s->rho, m);
        if (!(sp <= lam)) lam = sp;  /* also catches NaN */
    }
    for (int64_t e = e0; e < e0 + 2; e++) {
        int64_t i = e == e0 ? st : st + n - 1;
        double sp = fabs(a->UbQ[e] / a->UbA[e]) + wave_speed(a->UbA[e], beta[i], s->rho, m);
        if (!(sp <= lam)) lam = sp;
    }
    return lam;
}

double cell_speed_max(const hemo_sim *s, int64_t v) {
    const hemo_arrays *a = &s->a;
    int64_t st = a->vstart[v];
    double m = ROW(a->cp, C_M, a->n_cells)[st];
    if (m == 0.5) return speed_max(s, st, a->vn[v], 2 * v, 0.5);
    return speed_max(s, st, a->vn[v], 2 * v, m);
}

/* min over vessels of dz / lam (the time step at Courant number 1), or 0 when a vessel
 * reported an unhealthy state (info then names the cell). */
double courant_time_step(hemo_sim *s, int64_t *info) {
    const hemo_arrays *a = &s->a;
    double dt1 = 1e300;
    for (int64_t v = 0; v < a->n_vessels; v++) {
        double lam = s->lam_v[v];
        if (!(lam > 0.0 && lam < 1e300)) {  /* NaN, unhealthy (-1) or infinite */
            locate_bad_cell(s, info);
            return 0.0;
        }
        double d = ROW(a->cp, C_DZ, a->n_cells)[a->vstart[v]] / lam;
        if (d < dt1) dt1 = d;
    }
    return dt1;
}

/* the Courant-1 time step of the current cells and boundary states (the first step) */
double initial_courant_step(hemo_sim *s, int64_t *info) {
    for (int64_t v = 0; v < s->a.n_vessels; v++) s->lam_v[v] = cell_speed_max(s, v);
    return courant_time_step(s, info);
}

/* Phi = -(F_{i+1/2} - F_{i-1/2})/dz + friction (+ taper source) of vessel v's cells. */
void cell_rates(const hemo_sim *s, int64_t v, double *PhiA, double *PhiQ) {
    const hemo_arrays *a = &s->a;
    int64_t st = a->vstart[v], n = a->vn[v], f0 = st + v, nc = a->n_cells;
    double inv_dz = 1.0 / ROW(a->cp, C_DZ, nc)[st];
    const double *kr = ROW(a->cp, C_KR, nc);
    for (int64_t j = 0; j < n; j++) {
        int64_t i = st + j, f = f0 + j;
        PhiA[i] = -(s->FA[f + 1] - s->FA[f]) * inv_dz;
        PhiQ[i] = -(s->FQ[f + 1] - s->FQ[f]) * inv_dz - kr[i] * a->Q[i] / a->A[i];
    }
    if (ROW(a->cp, C_TAPER, nc)[st] != 0.0) {
        double inv_rho = 1.0 / s->rho;
        taper_rows tr = taper_rows_of(a);
        for (int64_t i = st; i < st + n; i++) PhiQ[i] += taper_source(&tr, a->A[i], i, inv_rho);
    }
}
