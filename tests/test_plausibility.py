"""Plausibility: values orders of magnitude outside physiology are refused with the likely
unit slip named (allow_unphysical = true runs them), a network whose inflow has no outlet is
refused, an implausible result is flagged, and the one-line failures of study samples,
deep nesting and ssp options.  No test depends on wall-clock time."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from hemo_fmu.cli import main
from hemo_fmu.errors import ScenarioError
from hemo_fmu.load import load_model
from hemo_fmu.lumped.heart import HeartParameters
from hemo_fmu.openbf import load_openbf
from hemo_fmu.scenario import load_scenario
from hemo_fmu.study import load_study, read_table, run_study
from hemo_fmu.study.spec import RESULT_COLUMNS, StudyError, study_from_dict

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"
CCA_TEXT = (SCENARIOS / "cca.toml").read_text().replace(
    'file = "data/', f'file = "{(SCENARIOS / "data").as_posix()}/')
ALLOW = ("[scenario]\n", "[scenario]\nallow_unphysical = true\n")

# the unit mistakes: (old text of cca.toml, new text, field, the likely unit named)
MISTAKES = {
    "radius_in_cm": ("A0 = 2.20e-5", "radius = 0.2646", "vessels[0].radius", "is this in cm?"),
    "E_in_kPa": ("E = 700.0e3", "E = 700.0", "vessels[0].E", "is this in kPa?"),
    "A0_in_cm2": ("A0 = 2.20e-5", "A0 = 0.22", "vessels[0].A0", "is this in cm^2?"),
    "length_in_cm": ("length = 0.126", "length = 12.6", "vessels[0].length", "is this in cm?"),
    "h_in_mm": ("h = 0.30e-3", "h = 0.30", "vessels[0].h", "is this in mm?"),
    "period_in_ms": ("period = 1.1 ", "period = 1100 ", "run.period", "is this in ms?"),
    "R2_in_mmHg_s_per_mL": ("R2 = 1.78e9", "R2 = 13.4", "ports[1].R2", "is this in mmHg s/mL?"),
    "C_in_mL_per_mmHg": ("C = 1.75e-10", "C = 0.023", "ports[1].C", "is this in mL/mmHg?"),
    "inflow_1_m3_per_s": ('waveform = { file = "', 'waveform = { constant = 1.0 }\n# { file = "',
                          "ports[0].waveform", "far above"),
}


def _variant(tmp_path, case, old, new, allow=False):
    assert old in CCA_TEXT, f"cca.toml no longer holds {old!r}: update this test"
    text = CCA_TEXT.replace(old, new, 1)
    if allow:
        text = text.replace(*ALLOW, 1)
    path = tmp_path / f"{case}.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("case", sorted(MISTAKES))
def test_each_unit_mistake_is_refused_naming_the_unit(tmp_path, case, capsys):
    old, new, field, words = MISTAKES[case]
    path = _variant(tmp_path, case, old, new)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"hemo-fmu: error: {path}: {field}: "), err
    assert words in err and "allow_unphysical = true" in err and err.count("\n") == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # nothing written


@pytest.mark.parametrize("case", sorted(MISTAKES))
def test_allow_unphysical_lets_each_one_load(tmp_path, case):
    old, new, _, _ = MISTAKES[case]
    load_scenario(_variant(tmp_path, case, old, new, allow=True))


def test_allow_unphysical_must_be_a_boolean(tmp_path):
    path = _variant(tmp_path, "flag", "[scenario]\n", '[scenario]\nallow_unphysical = "yes"\n')
    with pytest.raises(ScenarioError, match=r"scenario\.allow_unphysical: 'yes' is not true/false"):
        load_scenario(path)


def _openbf_copy(tmp_path, old, new, allow=False):
    src = SCENARIOS / "data" / "boileau2015_cca"
    shutil.copytree(src, tmp_path / "m")
    path = tmp_path / "m" / "cca.yaml"
    text = path.read_text()
    assert old in text
    text = text.replace(old, new, 1)
    path.write_text(("allow_unphysical: true\n" if allow else "") + text)
    return path


def test_openbf_R0_in_cm_is_refused_and_allowed(tmp_path):
    path = _openbf_copy(tmp_path, "R0: 2.6485e-3", "R0: 0.26485")
    with pytest.raises(ScenarioError) as info:
        load_openbf(path)
    msg = str(info.value)
    assert "network[0] (common_carotid_artery).R0: 0.26485 m is far above" in msg, msg
    assert "is this in cm?" in msg and "allow_unphysical: true" in msg
    shutil.rmtree(tmp_path / "m")
    load_openbf(_openbf_copy(tmp_path, "R0: 2.6485e-3", "R0: 0.26485", allow=True))


def test_a_network_whose_inflow_has_no_outlet_is_refused(tmp_path):
    block = CCA_TEXT[CCA_TEXT.index('type = "windkessel"'):CCA_TEXT.index("P_out = 0.0")]
    closed = _variant(tmp_path, "closed", block, 'type = "reflective"\nRt = 1.0\n')
    with pytest.raises(ScenarioError, match=r"ports: the inflow at port 'inlet' has no outlet"):
        load_scenario(closed)
    load_scenario(_variant(tmp_path, "closed_ok", block, 'type = "reflective"\nRt = 1.0\n', allow=True))
    # a single pulse into a closed vessel (the review's R_t = 1 example) adds a finite volume
    load_scenario(SCENARIOS / "single_vessel_rt1.toml")


def test_every_bundled_scenario_study_and_openbf_model_loads():
    loaded = 0
    for path in sorted(SCENARIOS.glob("*.toml")) + sorted(SCENARIOS.glob("data/*/*.yaml")):
        if path.name.startswith("study_"):
            load_study(path)
        else:
            load_model(path)
        loaded += 1
    assert loaded >= 20


def test_a_probe_with_position_and_fraction_is_refused(tmp_path):
    path = _variant(tmp_path, "probe", 'name = "mid"\n', 'name = "mid"\nfraction = 0.5\n')
    text = path.read_text()
    assert "position" in text.split('name = "mid"')[1].split("[[")[0], "the probe lost its position"
    with pytest.raises(ScenarioError, match=r"probes\[1\]\.fraction: position and fraction both given"):
        load_scenario(path)


def test_an_implausible_result_is_flagged(tmp_path, capsys):
    path = _variant(tmp_path, "q1", *MISTAKES["inflow_1_m3_per_s"][:2], allow=True)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet", "--cycles", "1"]) == 0
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("hemo-fmu: warning:")]
    assert len(lines) == 1 and "far outside physiology" in lines[0] and '"plausible": false' in lines[0], err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["plausible"] is False and "mmHg" in summary["plausibility_warning"]


def test_a_physiological_result_is_plausible(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(SCENARIOS / "cca.toml"), "--out", str(out), "--quiet", "--cycles", "1"]) == 0
    assert "warning" not in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["plausible"] is True and summary["plausibility_warning"] is None


@pytest.mark.parametrize("option", [["--step", "-1"], ["--step", "0"], ["--step", "nan"],
                                    ["--cycles", "-3"], ["--cycles", "0"]])
def test_ssp_refuses_a_step_or_cycles_cosim_would_refuse(tmp_path, option, capsys):
    ssd = tmp_path / "x.ssd"
    argv = ["ssp", "heart_aortic_bifurcation", "-o", str(ssd), "--fmu-dir", str(tmp_path / "f")]
    assert main(argv + option) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"hemo-fmu: error: hemo-fmu ssp: {option[0]}: ") and "Fix:" in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["id", "status", "cycles", "message"])
def test_a_study_parameter_cannot_shadow_a_result_column(name):
    data = {"study": {"name": "s", "base": str(SCENARIOS / "cca.toml"), "design": "grid"},
            "parameters": [{"name": name, "type": "E", "vessels": ["cca"], "values": [0.9, 1.1]}]}
    with pytest.raises(StudyError, match=rf"parameters\[0\]\.name: '{name}' is a column of samples.csv"):
        study_from_dict(data, "s.toml", SCENARIOS)


def test_result_columns_cover_the_tables_own_columns():
    from hemo_fmu.study.execute import TAIL_COLUMNS
    assert set(TAIL_COLUMNS) | {"id", "block"} <= set(RESULT_COLUMNS)


def test_a_truncated_sample_file_is_recomputed_with_a_note(tmp_path, capsys):
    study = tmp_path / "s.toml"
    study.write_text(f'[study]\nname = "s"\nbase = "{(SCENARIOS / "cca.toml").as_posix()}"\n'
                     'design = "grid"\n[run]\ncell_size = 4.0e-3\nmax_cycles = 2\n'
                     '[[parameters]]\nname = "stiffness"\ntype = "E"\nvessels = ["cca"]\n'
                     'values = [0.8, 1.25]\n')
    out = tmp_path / "out"
    first = run_study(study, out, workers=0, progress=False)
    sample = out / "samples" / "000001.npz"
    sample.write_bytes(sample.read_bytes()[:100])  # a copy cut short
    capsys.readouterr()
    again = run_study(study, out, workers=0, progress=False)
    err = capsys.readouterr().err
    assert f"{sample}: not a complete sample file" in err and "sample 1 runs again" in err, err
    assert again.complete and len(read_table(out)) == 2
    strip = lambda rows: [{k: v for k, v in r.items() if k not in ("wall_time_s", "cpu_time_s")}
                          for r in rows]
    assert strip(again) == strip(first)


@pytest.mark.parametrize("suffix,command", [(".toml", "run"), (".yaml", "run"), (".toml", "study")])
def test_deeply_nested_input_is_one_line(tmp_path, suffix, command, capsys):
    path = tmp_path / f"deep{suffix}"
    path.write_text(("x = " if suffix == ".toml" else "x: ") + "[" * 5000 + "]" * 5000 + "\n")
    assert main([command, str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err == f"hemo-fmu: error: {path}: file: is nested too deeply to read. Fix: " + err.split("Fix: ")[1]
    assert err.count("\n") == 1 and "Traceback" not in err


def test_deeply_nested_input_is_named_by_the_readers(tmp_path):
    for suffix, load in ((".toml", load_scenario), (".yaml", load_openbf)):
        path = tmp_path / f"deep{suffix}"
        path.write_text(("x = " if suffix == ".toml" else "x: ") + "[" * 5000 + "]" * 5000 + "\n")
        with pytest.raises(ScenarioError, match="file: is nested too deeply to read"):
            load(path)


@pytest.mark.parametrize("name,value,words", [("E_max", 1e300, "far above"),
                                              ("E_max", 2.6, "is this in mmHg/mL?"),
                                              ("period", 800.0, "is this in ms?")])
def test_heart_parameters_far_outside_physiology_are_refused(name, value, words):
    with pytest.raises(ValueError, match=rf"heart parameter {name}: .*{words}".replace("?", r"\?")):
        HeartParameters(**{name: value}).check()
    HeartParameters().check()
