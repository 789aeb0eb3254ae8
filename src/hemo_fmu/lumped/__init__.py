"""0D models: the C core's (native/core/hemo_lumped.h) behind Python classes; the same
objects run in-process and inside the pythonfmu FMUs, and the native FMUs call the same C.

* ``LeftHeart``: time-varying elastance left ventricle (double-Hill activation),
  mitral valve from a left-atrial pressure, aortic valve exported as a Thevenin
  source (P_src = P_lv, R = R_av, open) for the 1D tree's inlet port.
* ``Windkessel3``: 3-element RCR terminal; Thevenin outputs (P_C, R1), step-mean
  inflow in, venous outflow out.
* ``VenousReturn`` (``lumped.venous_return``): systemic veins, right ventricle and lungs.

All take the step-mean flow the 1D unit returns (volume / macro step) and
integrate with it, so volume is conserved across units to round-off.
"""
from .heart import HeartParameters, LeftHeart, double_hill, double_hill_peak, lumped_check
from .windkessel import Windkessel3, WindkesselParameters

__all__ = ["HeartParameters", "LeftHeart", "Windkessel3", "WindkesselParameters", "double_hill",
           "double_hill_peak", "lumped_check"]
