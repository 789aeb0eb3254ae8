"""The layout of the kernel's flat arrays, and its status codes: their one home.

Every array the kernel steps is a set of rows per cell, face or vessel end (built by
network.py, read by kernel.py, ports.py, junctions.py, stenosis.py, steady.py and
simulation.py); this module names the rows, the port kinds, the waveform columns, the
clock's entries, the integrator codes and the status codes, so that each is declared
once.  The solver core numbers them the same way in native/core/layout.h
(tests/test_core.py holds the two equal): a change here is a change there, and a
rebuild of the core (pip install .).
"""
from __future__ import annotations

# Rows of the per-cell parameter array ``cp``.
# C_BETA, C_SQRTA0: the tube law's stiffness G and A0^m (beta and sqrt(A0) for the elastic
# law; physics.py); C_M: its exponent m (0.5 elastic, -0.5 Olufsen, the power law's m);
# C_C0: the wave speed at rest.  A vessel has one law: m is uniform along it.
# C_VISC: the wall's viscous term, VISC_NONE (elastic), VISC_KELVIN_VOIGT or VISC_OPENBF;
# C_CV: openBF's coefficient C_v = Gamma / (rho sqrt(A0)) [m^2/s] (its operator only).
(C_BETA, C_SQRTA0, C_A0, C_P0, C_KR, C_DZ, C_DBETA, C_DSQRTA0, C_BAL, C_C0, C_TAPER,
 C_VISC, C_M, C_CV) = range(14)
N_CELL_PARAMS = 14
VISC_NONE, VISC_KELVIN_VOIGT, VISC_OPENBF = range(3)
# Rows of the per-face parameter array ``fp``.
# F_BETA: the tube law's stiffness G at the face (beta for the elastic law)
# F_VISC: Gamma / A0 at the face [Pa s m^-1] (Kelvin-Voigt wall; 0 for an elastic wall)
F_BETA, F_A0, F_VISC = range(3)
N_FACE_PARAMS = 3

# Status codes returned by ``advance`` (and by the port, junction and stenosis solves)
OK, ERR_NONFINITE, ERR_SUPERSONIC, ERR_JUNCTION, ERR_PORT, ERR_MAXSTEPS, ERR_ARGUMENT = range(7)

# Newton's stopping rule in the boundary solves (ports.py, junctions.py, stenosis.py):
# stop after a step whose relative size is at most NEWTON_LAST_STEP.  Newton converges
# quadratically, so the error such a step leaves is of the order of its square, 1e-16:
# round-off.  (Waiting for a step at round-off to confirm it cost one more iteration per
# solve: sherwin55's two boundary solves per step took 12.6 us instead of 8.5; results
# moved by 3e-14 relative.)
NEWTON_LAST_STEP = 1e-8

# Entries of ``State.clock``
CLK_T, CLK_DT_PREV, CLK_STEPS, CLK_STARTED, CLK_DT1 = range(5)
N_CLOCK = 5

# Integrator codes (hemo_fmu.integrators maps names and CFL limits to them).
INT_AB2, INT_HANCOCK = 0, 1

# Port kinds (``ekind``)
K_JUNCTION, K_FLOW, K_PRESSURE, K_REFLECTIVE, K_THEVENIN, K_WINDKESSEL = range(6)
KIND_NAMES = {"flow": K_FLOW, "pressure": K_PRESSURE, "reflective": K_REFLECTIVE,
              "thevenin": K_THEVENIN, "windkessel": K_WINDKESSEL}

# Rows of the per-end array ``ep``: first what the layout fixes (the end's tube law, the
# reflection coefficient, the valve, the waveform index, the stenosis flag), then the port
# inputs, rows ``PORT_INPUTS``: what the outside sets between kernel calls (an FMU's
# inputs and tunable parameters, a study); they belong to the state (Simulation.get_state).
# The tube law: E_BETA, E_SQRTA0 its stiffness G and A0^m (beta and sqrt(A0) for the
# elastic law), E_M its exponent m (physics.py), E_C0 the wave speed at rest.
(E_BETA, E_SQRTA0, E_A0, E_P0, E_C0, E_M, E_RT, E_VALVE, E_WF, E_STEN,
 E_R, E_PS, E_R2, E_C, E_POUT, E_OPEN, E_VALUE, E_STEN_RV, E_STEN_RT, E_STEN_L) = range(20)
N_END_PARAMS = 20
PORT_INPUTS = slice(E_R, E_STEN_L + 1)
# E_STEN = 1 on the upstream end of a stenosis node (stenosis.py), whose Young-Tsai
# coefficients sit beside it: E_STEN_RV [Pa s m^-3], E_STEN_RT [Pa s^2 m^-6] and the
# inertance E_STEN_L [Pa s^2 m^-3]
# Rows of the per-end dynamic port state ``pstate``
# S_DADT: the boundary state's dA/dt over the last step (a viscous wall's port pressure)
S_PC, S_QPREV, S_VOUT, S_DADT = range(4)
N_PORT_STATE = 4

# Columns of a probe's parameters (network.probe_arrays): the tube law at the probe and its
# wall's viscous part (PR_VISC_K: Gamma / A0 for the Kelvin-Voigt term, C_v rho for openBF's;
# PR_VISC_TERM: the vessel's VISC_*)
PR_G, PR_A0M, PR_P0, PR_M, PR_VISC_K, PR_VISC_TERM = range(6)
N_PROBE_PAR = 6
# What a probe sample holds (Simulation.advance): the total pressure (elastic + the wall's
# viscous part) [Pa], Q [m^3/s], A [m^2], u [m/s], the elastic pressure [Pa]
SMP_P, SMP_Q, SMP_A, SMP_U, SMP_P_ELASTIC = range(5)
N_SAMPLE_VALUES = 5

# Waveform kinds
WF_TABLE, WF_HALF_SINE, WF_CONSTANT = range(3)
# Columns of ``wf_par``
WP_PERIOD, WP_SCALE, WP_AMPLITUDE, WP_DURATION = range(4)
