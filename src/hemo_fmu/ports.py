"""Port laws: every vessel end that is not a junction, solved through its outgoing characteristic.

The laws themselves are the solver core's (native/core/ports.c; docs/method.md, "Ports"):
a port gets the outgoing Riemann invariant of its end and returns the boundary state
(A, Q) that satisfies both the invariant and its law:

* flow:        q_out(A) = s Q(t)                       (Newton)
* pressure:    P(A) = P(t)                             (explicit)
* reflective:  incoming v = v0 - R_t (w - w0)          (explicit, exact inverse)
* Thevenin:    P(A) - R q_out(A) = P_s                 (Newton; f' > 0 when subsonic),
               a one-way valve closes (Q = 0) instead of letting flow run backwards,
               and ``open = 0`` closes it from outside
* Windkessel:  Thevenin with the capacitor as its source: P_C solved exactly over each
               step with the volume that passed, implicit in the boundary solve.

Q in results and in the volume integrals is always in the vessel's direction
(proximal -> distal), so an inlet reports the flow into the tree and an outlet the flow
out of it.  This module names the rows of the per-end arrays that the Python side sets
(rows.py is their one home).
"""
from __future__ import annotations

# The rows of the per-end arrays, port kinds, waveform columns (rows.py; re-exported)
from .rows import (  # noqa: F401
    E_A0, E_BETA, E_C, E_C0, E_M, E_OPEN, E_P0, E_POUT, E_PS, E_R, E_R2, E_RT, E_SQRTA0,
    E_STEN, E_STEN_L, E_STEN_RT, E_STEN_RV, E_VALUE, E_VALVE, E_WF, KIND_NAMES, K_FLOW, K_JUNCTION,
    K_PRESSURE, K_REFLECTIVE, K_THEVENIN, K_WINDKESSEL, N_END_PARAMS, N_PORT_STATE,
    PORT_INPUTS, S_PC, S_QPREV, S_VOUT, WF_CONSTANT, WF_HALF_SINE, WF_TABLE, WP_AMPLITUDE,
    WP_DURATION, WP_PERIOD, WP_SCALE)
