"""The bundled co-simulation systems by name: their definitions, as data (no numpy, no FMU
code: ``hemo-fmu scenarios`` lists them without loading the solver).  ``hemo_fmu.systems.
bundled`` builds their FMUs and writes their .ssd; ``hemo_fmu.systems.cache`` keeps both in
the user cache."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class BundledSystem:
    name: str
    tree_scenario: str  # file in scenarios/
    description: str
    cycles: int  # the default experiment's length in heart periods
    venous: bool = False
    heart: dict = field(default_factory=dict)  # HeartParameters overrides (SI)
    venous_params: dict = field(default_factory=dict)  # VenousReturnParameters overrides (SI)
    windkessel: dict = field(default_factory=dict)  # WindkesselParameters overrides for every outlet
    step_size: float = 1.0e-3
    probes: bool = True  # record the tree's probe pressures

    @property
    def period(self) -> float:
        from ..lumped.heart import HeartParameters
        return float(self.heart.get("period", HeartParameters().period))


# Closed loop: the initial state is the loop's periodic state at the start of a beat, measured
# by running 60 beats from the defaults (VenousReturnParameters' target pressures, V_lv0 =
# 135 mL, P_C0 = 80 mmHg; `python benchmarks/cosim.py settle`), so that the 50 beats of the
# default experiment start near it (from the defaults the loop drifts for ~40 beats while
# blood shifts from the lungs to the systemic veins).  The tree starts empty (at P = 0) and
# takes its 9.7 mL of stressed volume from the heart in the first beat: P_sv0 carries that
# volume (646.70 Pa measured + 9.7 mL x E_sv = 654.34 Pa), so the total is the settled one.
CLOSED_LOOP_VENOUS = {"P_sv0": 654.34, "P_rv0": 317.13, "P_pa0": 1978.37, "P_pu0": 1197.93}  # Pa
CLOSED_LOOP_HEART = {"V_lv0": 1.1229e-4}  # m^3 (112.3 mL)
CLOSED_LOOP_WINDKESSEL = {"P_C0": 10806.3}  # Pa (81.05 mmHg)

BUNDLED_SYSTEMS = {
    "heart_aortic_bifurcation": BundledSystem(
        "heart_aortic_bifurcation", "fmu_aortic_bifurcation.toml",
        "heart -> aortic bifurcation (3 vessels) -> two Windkessels", cycles=10),
    "heart_circle_of_willis": BundledSystem(
        "heart_circle_of_willis", "fmu_circle_of_willis.toml",
        "heart -> 33-vessel aorta and circle of Willis -> 11 Windkessels", cycles=5, probes=False),
    "closed_loop": BundledSystem(
        "closed_loop", "fmu_aortic_bifurcation.toml",
        "closed circulation: heart -> aortic bifurcation -> two Windkessels -> venous and "
        "pulmonary return -> heart", cycles=50, venous=True, venous_params=CLOSED_LOOP_VENOUS,
        heart=CLOSED_LOOP_HEART, windkessel=CLOSED_LOOP_WINDKESSEL),
}


def bundled_system(name) -> BundledSystem:
    try:
        return BUNDLED_SYSTEMS[name]
    except KeyError:
        raise KeyError(f"no bundled system {name!r}; known: {', '.join(BUNDLED_SYSTEMS)}") from None


__all__ = ["BundledSystem", "BUNDLED_SYSTEMS", "bundled_system", "CLOSED_LOOP_VENOUS",
           "CLOSED_LOOP_HEART", "CLOSED_LOOP_WINDKESSEL"]
