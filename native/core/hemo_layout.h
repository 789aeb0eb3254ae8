/* The layout fill: every derived number of a network's flat arrays from its primary
 * description and the run's parameters.
 *
 * The primary description (src/hemo_fmu/network.py, PrimaryLayout) is the model sampled
 * where the arrays need it: the rest area A0, the elastic stiffness beta and the wall's
 * Kelvin-Voigt coefficient Gamma at every cell centre, face (the vessel's cell boundaries,
 * ends included) and probe point, and per vessel its tube law and constants.  The
 * parameters are what a tree FMU lets its user change: the blood's rho and mu, a factor on
 * each vessel's beta, each vessel's Gamma (the value at its midpoint) and each stenosis's
 * throat area ratio.  hemo_layout_fill writes from them the cell rows cp (C_*), the face
 * rows fp (F_*), the ends' tube law and stenosis rows of ep, the probes' rows probe_par
 * (PR_*) and the ends' wall viscous part (the rows of layout.h).
 *
 * The formulas (docs/method.md): the tube laws' parameters (hemo_law_parameters), the
 * friction coefficient, the taper source's rest-state balance (well-balancing), the
 * viscous wall's coefficients and Young and Tsai's stenosis coefficients.
 *
 * No function allocates, keeps state or touches a global: they are reentrant.  A function
 * that returns an int returns HEMO_LAYOUT_OK or HEMO_LAYOUT_INVALID and, for the latter,
 * writes one line (NUL-terminated, at most len bytes) to msg; msg may be NULL.  Arrays are
 * C-ordered, double or int64_t; SI units throughout.  Included from hemo_core.h. */
#ifndef HEMO_LAYOUT_FILL_H
#define HEMO_LAYOUT_FILL_H

#include <stddef.h>
#include <stdint.h>

enum { HEMO_LAYOUT_OK = 0, HEMO_LAYOUT_INVALID = 1 };

/* tube laws (the law codes of the primary; physics.TUBE_LAWS in this order) */
enum { LAW_ELASTIC, LAW_OLUFSEN, LAW_POWER, N_LAWS };

/* Sizes: nv vessels, nc cells, nf = nc + nv faces, ne = 2 nv ends, ns stenoses, np probe
 * points.  Vessel v has the cells vstart[v] .. vstart[v] + vn[v] - 1 and the faces
 * vstart[v] + v .. vstart[v] + v + vn[v] (its proximal end at the first, its distal end,
 * z = its length, at the last); its ends are 2 v (proximal) and 2 v + 1 (distal). */
typedef struct hemo_primary {
    int64_t n_vessels, n_cells, n_stenoses, n_probes;
    /* per vessel [nv] */
    const int64_t *vstart;      /* first cell */
    const int64_t *vn;          /* cells (>= 1) */
    const int64_t *law;         /* LAW_* */
    const int64_t *tapered;     /* 1 when A0 or beta vary along the vessel (elastic law only) */
    const int64_t *visc_term;   /* the term a viscous wall enters by: VISC_KELVIN_VOIGT or
                                   VISC_OPENBF (whether it is viscous: the Gamma parameter) */
    const double *p0;           /* pressure at which A = A0 [Pa] */
    const double *k1, *k2, *k3; /* Olufsen's Eh/r0 = k1 exp(k2 r0) + k3: [Pa], [1/m], [Pa] */
    const double *p_collapse;   /* the power law's collapse pressure [Pa] (< p0) */
    const double *profile;      /* the velocity profile's gamma [-] (2: Poiseuille) */
    const double *dz;           /* cell length: the vessel's length / vn [m] */
    const double *gamma_mid;    /* Gamma at the midpoint of the sampled Gamma(z) [Pa s m]
                                   (0: no Gamma(z) to scale) */
    /* per cell [nc]: at the cell centres */
    const double *cell_A0;      /* [m^2] */
    const double *cell_beta;    /* elastic stiffness before the beta scale [Pa/m] */
    const double *cell_Gamma;   /* Kelvin-Voigt coefficient Gamma(z) [Pa s m] (0 if none) */
    const double *cell_A0_15;   /* A0^(3/2) [m^3]: the power the taper's rest-state balance
                                   takes, computed where the primary is (numpy's on the
                                   Python side: the balance is a difference that cancels to a
                                   few ulp, and the recorded results took numpy's power) */
    /* per face [nf]: at the faces */
    const double *face_A0, *face_beta, *face_Gamma, *face_A0_15;  /* as the cells' */
    /* per stenosis [ns] */
    const int64_t *sten_end;    /* its upstream end (0 .. ne - 1) */
    const double *sten_A0;      /* the unobstructed area [m^2] */
    const double *sten_length;  /* L_s [m] */
    const double *sten_Kv;      /* Young-Tsai's K_v [-], NaN: 32 (L_s / D0) (A0 / A_s)^2 */
    const double *sten_Kt;      /* K_t [-] (1.52) */
    const double *sten_Ku;      /* the inertance's K_u [-] (1.2; 0: quasi-steady) */
    /* per probe point [np] */
    const int64_t *probe_vessel;                        /* its vessel */
    const double *probe_A0, *probe_beta, *probe_Gamma;  /* as the cells', at the point */
} hemo_primary;

/* What the parameters set. */
typedef struct hemo_layout_params {
    double rho;                 /* blood density [kg/m^3] (> 0) */
    double mu;                  /* blood viscosity [Pa s] (>= 0) */
    const double *beta_scale;   /* [nv] factor on each vessel's beta [-] (> 0) */
    const double *Gamma;        /* [nv] each vessel's Gamma [Pa s m] (>= 0): 0 an elastic
                                   wall; else the sampled Gamma(z) scaled by
                                   Gamma / gamma_mid, or Gamma uniform if gamma_mid = 0 */
    const double *area_ratio;   /* [ns] each stenosis's throat area A_s / A0 (in (0, 1]) */
} hemo_layout_params;

/* Fill the derived rows.
 *   cp        [N_CELL_PARAMS][nc]  out: every row
 *   fp        [N_FACE_PARAMS][nf]  out: every row
 *   ep        [N_END_PARAMS][ne]   in/out: writes E_BETA, E_SQRTA0, E_A0, E_P0, E_C0, E_M
 *                                  of every end and E_STEN, E_STEN_RV, E_STEN_RT, E_STEN_L of
 *                                  every end (0 but on the stenoses' upstream ends); every
 *                                  other row (the ports' values) is the caller's
 *   probe_par [np][N_PROBE_PAR]    out: the tube law and the wall's viscous part at each probe
 *                                  point; may be NULL when np = 0
 *   end_visc  [2][ne]              out: each end's wall viscous part, row 0 its term
 *                                  (VISC_*), row 1 its coefficient (Gamma / A0 for the
 *                                  Kelvin-Voigt term [Pa s m^-1], Gamma / sqrt(A0) for
 *                                  openBF's [Pa s]); may be NULL
 * Returns HEMO_LAYOUT_OK, or HEMO_LAYOUT_INVALID (and msg) on an invalid input, having then
 * written part of the outputs. */
HEMO_API int hemo_layout_fill(const hemo_primary *p, const hemo_layout_params *par, double *cp,
                              double *fp, double *ep, double *probe_par, double *end_visc,
                              char *msg, size_t len);

/* The probe rows alone (what hemo_layout_fill writes to probe_par) for n points of the
 * primary's vessels: vessel [n], A0 [m^2], beta [Pa/m, before the scale], Gamma [Pa s m]
 * [n] each; probe_par [n][N_PROBE_PAR] out. */
HEMO_API int hemo_layout_probe_rows(const hemo_primary *p, const hemo_layout_params *par,
                                    int64_t n, const int64_t *vessel, const double *A0,
                                    const double *beta, const double *Gamma, double *probe_par,
                                    char *msg, size_t len);

/* A tube law's (m, G [Pa m^(-2m)], A0^m, c0 [m/s]) at n rest areas A0 [m^2] with the elastic
 * stiffness beta [Pa/m] (elastic and power laws; olufsen ignores it, may be NULL), rho
 * [kg/m^3], p0 [Pa], Olufsen's k1 [Pa], k2 [1/m], k3 [Pa] and the power law's P_collapse
 * [Pa]; the outputs [n] each. */
HEMO_API int hemo_law_parameters(int64_t law, int64_t n, const double *A0, const double *beta,
                                 double rho, double p0, double k1, double k2, double k3,
                                 double p_collapse, double *m, double *G, double *A0m,
                                 double *c0, char *msg, size_t len);

/* Olufsen's Eh/r0 = k1 exp(k2 r0) + k3 [Pa] of a lumen radius r0 [m] (k1 [Pa], k2 [1/m],
 * k3 [Pa]): the stiffness the olufsen law's rows take. */
HEMO_API double hemo_olufsen_stiffness(double r0, double k1, double k2, double k3);

/* K_R = 2 pi (gamma + 2) mu / rho [m^2/s] of the velocity profile gamma. */
HEMO_API double hemo_friction_coefficient(double gamma, double mu, double rho);

/* Young and Tsai's R_v [Pa s m^-3] and R_t [Pa s^2 m^-6] of a stenosis of throat area A_s
 * [m^2] and length L_s [m] in a vessel of rest area A0 [m^2] (Kv NaN: the default). */
HEMO_API void hemo_young_tsai_coefficients(double A0, double A_s, double length, double mu,
                                           double rho, double Kv, double Kt, double *Rv,
                                           double *Rt);

/* The inertance L = K_u rho L_s / A0 [Pa s^2 m^-3]. */
HEMO_API double hemo_young_tsai_inertance(double A0, double length, double rho, double Ku);

#endif
