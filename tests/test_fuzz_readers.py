"""Fuzzing the scenario and study readers: whatever TOML a user writes, the reader returns a
valid model or raises a HemoError (a named error); never another exception.

Two kinds of input: random TOML trees over the readers' own key names (so that the fuzzing
reaches past the first "unknown key"), and a bundled scenario/study with one value replaced
by a random one (so that it reaches the deep checks).
"""
from __future__ import annotations

import copy
import datetime as dt
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings, strategies as st

from hemo_fmu.errors import HemoError
from hemo_fmu.model import Model
from hemo_fmu.scenario import model_from_dict
from hemo_fmu.study.spec import Study, study_from_dict

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"
KEYS = ["scenario", "name", "units", "blood", "rho", "mu", "run", "period", "max_cycles", "cycles",
        "tolerance", "cfl", "output_dt", "end_time", "vessels", "length", "A0", "radius", "E", "h",
        "nu", "beta", "gamma", "cells", "cell_size", "P_ext", "start_node", "end_node", "ports",
        "at", "type", "waveform", "file", "kind", "amplitude", "duration", "constant", "value",
        "R1", "R2", "R_total", "C", "P_out", "Rt", "external", "probes", "vessel", "position",
        "fraction", "junctions", "ends", "output", "plot_vessel", "plot_probes", "study", "base",
        "design", "samples", "seed", "parameters", "values", "distribution", "low", "high",
        "pwv", "from", "to", "x", ""]
STRINGS = st.one_of(st.sampled_from(["cca", "cca:proximal", "cca:distal", "flow", "windkessel",
                                     "half_sine", "grid", "lhs", "E", "R2", "SI", "inlet", "mid",
                                     "cca.toml", "../x", "a,b", "a\nb", ""]), st.text(max_size=8))
NUMBERS = st.one_of(st.integers(-10**12, 10**12), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0, 1, -1, 0.5, 1e-12, 1e300, 2**63 - 1]))
SCALARS = st.one_of(NUMBERS, st.booleans(), STRINGS, st.just(dt.date(2020, 1, 1)),
                    st.just(dt.time(12, 0)))
TREES = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.sampled_from(KEYS), inner, max_size=6)), max_leaves=30)
TOP = st.dictionaries(st.sampled_from(KEYS), TREES, max_size=8)
FUZZ = settings(max_examples=int(__import__("os").environ.get("FUZZ_EXAMPLES", 150)), deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _read_scenario(data):
    try:
        model = model_from_dict(data, "fuzz.toml", SCENARIOS)
    except HemoError:
        return
    assert isinstance(model, Model) and model.vessels


def _read_study(data):
    try:
        study = study_from_dict(data, "fuzz_study.toml", SCENARIOS)
    except HemoError:
        return
    assert isinstance(study, Study)


def _leaves(tree, path=()):
    """Paths to every value of a TOML tree (into tables and arrays)."""
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield from _leaves(v, path + (i,))
    if path:
        yield path


def _replace(tree, path, value):
    tree = copy.deepcopy(tree)
    node = tree
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return tree


CCA = tomllib.loads((SCENARIOS / "cca.toml").read_text())
BIFURCATION = tomllib.loads((SCENARIOS / "aortic_bifurcation.toml").read_text())
STUDY = tomllib.loads((SCENARIOS / "study_cca.toml").read_text())


@FUZZ
@given(TOP)
def test_random_trees_are_a_model_or_a_named_error(data):
    _read_scenario(data)
    _read_study(data)


@FUZZ
@given(st.sampled_from([CCA, BIFURCATION]), st.data(), TREES)
def test_a_scenario_with_one_value_changed_is_a_model_or_a_named_error(base, data, value):
    path = data.draw(st.sampled_from(list(_leaves(base))))
    _read_scenario(_replace(base, path, value))


@FUZZ
@given(st.data(), TREES)
def test_a_study_with_one_value_changed_is_a_study_or_a_named_error(data, value):
    path = data.draw(st.sampled_from(list(_leaves(STUDY))))
    _read_study(_replace(STUDY, path, value))
