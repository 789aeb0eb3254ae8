/* The rows of the core's flat arrays, the port kinds and the status codes.
 *
 * These are the numbers of src/hemo_fmu/rows.py (the Python side builds the arrays);
 * tests/test_core_layout.py holds the two to the same values. */
#ifndef HEMO_LAYOUT_H
#define HEMO_LAYOUT_H

/* rows of the per-cell parameters cp[row * n_cells + i] */
enum { C_BETA, C_SQRTA0, C_A0, C_P0, C_KR, C_DZ, C_DBETA, C_DSQRTA0, C_BAL, C_C0, C_TAPER,
       C_VISC, C_M, C_CV, N_CELL_PARAMS };
/* the wall's viscous term of a vessel (C_VISC) */
enum { VISC_NONE, VISC_KELVIN_VOIGT, VISC_OPENBF };
/* rows of the per-face parameters fp[row * n_faces + f] */
enum { F_BETA, F_A0, F_VISC, N_FACE_PARAMS };
/* rows of the per-end parameters ep[row * n_ends + e]; E_R .. E_STEN_RT are port inputs */
enum { E_BETA, E_SQRTA0, E_A0, E_P0, E_C0, E_M, E_RT, E_VALVE, E_WF, E_STEN, E_R, E_PS, E_R2,
       E_C, E_POUT, E_OPEN, E_VALUE, E_STEN_RV, E_STEN_RT, E_STEN_L, N_END_PARAMS };
/* rows of the per-end port state pstate[row * n_ends + e] */
/* S_DADT: the boundary state's dA/dt over the last step (a viscous wall's port pressure) */
enum { S_PC, S_QPREV, S_VOUT, S_DADT, N_PORT_STATE };
/* entries of the clock */
enum { CLK_T, CLK_DT_PREV, CLK_STEPS, CLK_STARTED, CLK_DT1, N_CLOCK };
/* integrators */
enum { INT_AB2, INT_HANCOCK };
/* port kinds */
enum { K_JUNCTION, K_FLOW, K_PRESSURE, K_REFLECTIVE, K_THEVENIN, K_WINDKESSEL };
/* waveform kinds and the columns of wf_par[w * N_WF_PAR + col] */
enum { WF_TABLE, WF_HALF_SINE, WF_CONSTANT };
enum { WP_PERIOD, WP_SCALE, WP_AMPLITUDE, WP_DURATION, N_WF_PAR };
/* columns of a probe's parameters probe_par[p * N_PROBE_PAR + col]: the tube law at the
 * probe (G, A0^m, p0, m) and its wall's viscous part (the coefficient and the term, VISC_*:
 * Kelvin-Voigt Gamma / A0, openBF's C_v rho) */
enum { PR_G, PR_A0M, PR_P0, PR_M, PR_VISC_K, PR_VISC_TERM, N_PROBE_PAR };
/* what a probe sample holds, samples[k][p][col] */
enum { SMP_P, SMP_Q, SMP_A, SMP_U, SMP_P_ELASTIC, N_SAMPLE_VALUES };

/* status codes (info[1]) */
enum { OK, ERR_NONFINITE, ERR_SUPERSONIC, ERR_JUNCTION, ERR_PORT, ERR_MAXSTEPS, ERR_ARGUMENT };

/* Newton's stopping rule of every boundary solve: stop after a step whose relative size
 * is at most this (quadratic convergence leaves an error of its square: round-off). */
#define NEWTON_LAST_STEP 1e-8

#endif
