"""Described FMUs: SI units on every Real variable, descriptions, a default experiment, schema-valid,
and nothing of the build machine's file system inside the FMU."""
from __future__ import annotations

import hashlib
import json
import os
import re
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from support.fmus import fmus  # noqa: F401

WHICH = ["heart", "windkessel", "venous_return", "aorta_test"]

# SI base-unit exponents (kg, m, s) written out here, independently of hemo_fmu.units
_BASE = {"Pa": (1, -1, -2), "m3": (0, 3, 0), "s": (0, 0, 1), "kg": (1, 0, 0), "m": (0, 1, 0), "1": (0, 0, 0)}


def _exponents(unit):
    """'Pa.s/m3' -> (1, -4, -1): products with '.', one division, trailing integer powers."""
    num, _, den = unit.partition("/")
    total = [0, 0, 0]
    for sign, part in ((1, num), (-1, den)):
        for factor in filter(None, part.split(".")):
            name, power = re.fullmatch(r"([A-Za-z]+|1)(\d*)", factor).groups()
            for k, e in enumerate(_BASE[name]):
                total[k] += sign * e * int(power or 1)
    return tuple(total)


def _md(path):
    with zipfile.ZipFile(path) as zf:
        return ET.fromstring(zf.read("modelDescription.xml"))


@pytest.mark.parametrize("which", WHICH)
def test_every_real_variable_has_a_defined_si_unit(fmus, which):
    root = _md(fmus[which])
    units = {u.get("name"): u for u in root.find("UnitDefinitions")}
    reals = [(v.get("name"), v.find("Real")) for v in root.iter("ScalarVariable") if v.find("Real") is not None]
    assert reals
    for name, real in reals:
        unit = real.get("unit")
        assert unit in units, f"{which}: {name} has unit {unit!r}, not in UnitDefinitions"
    for name, el in units.items():
        base = el.find("BaseUnit")
        declared = tuple(int(base.get(k, "0")) for k in ("kg", "m", "s"))
        assert declared == _exponents(name), f"{which}: unit {name} declares {declared}"
        assert not set(base.attrib) - {"kg", "m", "s"}
    # every unit defined is used (no dead definitions)
    assert set(units) == {real.get("unit") for _, real in reals}


def test_named_variables_carry_their_units(fmus):
    from fmpy import read_model_description

    expected = {
        "heart": {"aorta.P_src": "Pa", "aorta.R": "Pa.s/m3", "aorta.Q": "m3/s", "V_lv": "m3",
                  "E_max": "Pa/m3", "R_mv": "Pa.s/m3", "period": "s", "m1": "1", "V_lv0": "m3"},
        "windkessel": {"C": "m3/Pa", "R2": "Pa.s/m3", "inlet.Q": "m3/s", "P_C0": "Pa"},
        "venous_return": {"lambda_rv": "1/m3", "E_sv": "Pa/m3", "Q_in_1": "m3/s", "V_total": "m3"},
        "aorta_test": {"root.Q": "m3/s", "root.P": "Pa", "root.R": "Pa.s/m3", "mid.P": "Pa",
                       "blood.rho": "kg/m3", "blood.mu": "Pa.s", "cfl": "1", "V_vessels": "m3",
                       "aorta.beta_scale": "1"},
    }
    for which, units in expected.items():
        md = read_model_description(fmus[which])
        got = {v.name: v.unit for v in md.modelVariables}
        assert {n: got[n] for n in units} == units, which
        assert all(v.displayUnit == "mmHg" for v in md.modelVariables if v.unit == "Pa")


def test_pressure_display_unit_is_mmhg(fmus):
    root = _md(fmus["heart"])
    pa = next(u for u in root.find("UnitDefinitions") if u.get("name") == "Pa")
    display = {d.get("name"): float(d.get("factor")) for d in pa.findall("DisplayUnit")}
    # FMI 2.0: value_display = factor * value_unit; 1 mmHg = 133.322387415 Pa
    assert display["mmHg"] * 133.322387415 == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("which", WHICH)
def test_schema_valid_described_and_with_a_default_experiment(fmus, which):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus[which])) == []  # includes the FMI 2.0 XSD (fmpy's schema copy)
    md = read_model_description(fmus[which], validate=True)
    assert all(v.description for v in md.modelVariables), [v.name for v in md.modelVariables
                                                           if not v.description]
    ex = md.defaultExperiment
    assert ex is not None and float(ex.stopTime) > float(ex.startTime) and float(ex.stepSize) > 0
    # the model description says what the host needs
    assert "nothing needed on the host" in md.description  # a native FMU


@pytest.mark.parametrize("which", WHICH)
def test_a_python_fmu_says_what_its_host_needs(python_fmus, which):
    from fmpy import read_model_description

    assert "pip install numpy scipy" in read_model_description(python_fmus[which]).description


def test_parameters_are_listed_with_units(fmus):
    """fmpy's `info` command prints inputs and outputs only (fmpy.dump's default causalities);
    its API lists the parameters, each with its unit."""
    from fmpy.util import fmu_info

    text = fmu_info(str(fmus["heart"]), causalities=["parameter"])
    rows = [line.split() for line in text.splitlines() if " parameter " in line]
    assert len(rows) == 12
    assert all(row[3] in ("s", "Pa/m3", "m3", "1", "Pa.s/m3") for row in rows), rows


def _build_machine_paths(fmus):
    import hemo_fmu

    needles = {str(fmus["dir"]), str(fmus["scenario"].parent), str(Path(hemo_fmu.__file__).parents[2]),
               sys.prefix, os.getcwd(), str(Path.home())}
    return {n.encode() for n in needles if len(n) > 1}


@pytest.mark.parametrize("flavour", ["native", "python"])
def test_no_build_machine_path_inside_the_fmu(request, flavour):
    """Only the record of the build Python (for hosts without Python, pythonfmu FMUs) names
    this machine; nothing in a native FMU does (its binaries included)."""
    fmus = request.getfixturevalue(f"{flavour}_fmus")
    needles = _build_machine_paths(fmus)
    for which in WHICH:
        with zipfile.ZipFile(fmus[which]) as zf:
            for item in zf.infolist():
                if item.filename == "resources/python_runtime.txt":
                    continue
                data = zf.read(item)
                found = [n for n in needles if n in data]
                assert not found, f"{which}: {item.filename} holds {found}"
    if flavour == "native":
        return
    with zipfile.ZipFile(fmus["aorta_test"]) as zf:
        unit = json.loads(zf.read("resources/hemo_fmu/unit.json"))
        assert b"libpython=" in zf.read("resources/python_runtime.txt")
    assert unit["scenario_file"] == "aorta_test.toml"
    assert unit["scenario_sha256"] == hashlib.sha256(fmus["scenario"].read_bytes()).hexdigest()


def test_a_portable_fmu_holds_no_path_of_the_build_machine(fmus, tmp_path):
    from hemo_fmu.fmu.build import build_windkessel

    path = build_windkessel(tmp_path / "wk_portable.fmu", portable=True)
    needles = _build_machine_paths(fmus) | {str(tmp_path).encode()}
    with zipfile.ZipFile(path) as zf:
        assert "resources/python_runtime.txt" not in zf.namelist()
        for item in zf.infolist():
            found = [n for n in needles if n in zf.read(item)]
            assert not found, f"{item.filename} holds {found}"
