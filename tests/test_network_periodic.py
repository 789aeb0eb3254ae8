"""The two application networks reach a periodic state with plausible haemodynamics.

Full runs at the bundled 1 mm resolution (about 30-40 s each): the periodic-state loop
must converge within the scenario's max_cycles, the aortic-root pressure must be in a
plausible range, and the circle of Willis must show the flow reversals its anatomy
predicts: bidirectional flow in the posterior communicating arteries (they connect the
carotid and vertebro-basilar systems, whose pressures cross during the cycle) and
diastolic back-flow in the upper-limb arteries (high peripheral resistance with a
compliant proximal aorta).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hemo_fmu import Simulation, load_scenario
from hemo_fmu.physics import MMHG

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
pytestmark = pytest.mark.slow  # two full network runs, about a minute and a half together


@pytest.fixture(scope="module")
def circle_of_willis():
    return Simulation(load_scenario(SCENARIOS / "circle_of_willis.toml")).run()


@pytest.fixture(scope="module")
def sherwin55():
    return Simulation(load_scenario(SCENARIOS / "sherwin55.toml")).run()


def test_circle_of_willis_is_periodic_with_physiological_root_pressure(circle_of_willis):
    r = circle_of_willis
    assert r.converged, f"not periodic after {r.cycles} cycles ({r.cycle_difference_mmHg} mmHg)"
    P = r.probe("v1", "P") / MMHG
    assert 100 < P.max() < 160 and 55 < P.min() < 95, f"aortic root {P.max():.1f}/{P.min():.1f} mmHg"


def test_circle_of_willis_flow_reverses_where_the_anatomy_predicts(circle_of_willis):
    r = circle_of_willis
    for v in ("v19", "v20"):  # L and R posterior communicating arteries
        Q = r.probe(v, "Q")
        assert Q.max() > 0 > Q.min(), f"{v}: no bidirectional flow ({Q.min():.3g}..{Q.max():.3g})"
    for v in ("v15", "v16"):  # brachial arteries: diastolic back-flow
        Q = r.probe(v, "Q")
        assert Q.min() < 0 < Q.mean(), f"{v}: no diastolic reversal ({Q.min():.3g}, mean {Q.mean():.3g})"
    # the carotids and the thoracic aorta carry forward flow throughout
    for v in ("v5", "v6", "v8"):
        assert np.all(r.probe(v, "Q") > 0), f"{v} reverses"


def test_sherwin55_is_periodic_with_a_physiological_pulse(sherwin55):
    r = sherwin55
    assert r.converged, f"not periodic after {r.cycles} cycles ({r.cycle_difference_mmHg} mmHg)"
    P = r.probe("v1", "P") / MMHG
    # purely reflective terminals (no peripheral resistance) set a low mean pressure;
    # the pulse pressure and its amplification towards the periphery are physiological
    assert 20 < P.max() - P.min() < 80, f"aortic pulse pressure {P.max() - P.min():.1f} mmHg"
    tibial = r.probe("v49", "P") / MMHG
    assert tibial.max() - tibial.min() > P.max() - P.min(), "no peripheral pulse amplification"
