"""The rest of the bad input: each case is a named error before any work (exit 2, nothing
written), absurd runs are refused with their estimate in the message."""
from __future__ import annotations

from pathlib import Path

import pytest

from hemo_fmu.cli import main
from hemo_fmu.errors import ScenarioError
from hemo_fmu.openbf import load_openbf
from hemo_fmu.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]
CCA_TEXT = (REPO / "scenarios" / "cca.toml").read_text().replace(
    'file = "data/', f'file = "{(REPO / "scenarios" / "data").as_posix()}/')

# case: (old text, new text, field named in the error, words in the error)
CASES = {
    # (the [[ports]] tables are cut off for this case: TOML itself refuses both)
    "scalar_ports": ("[scenario]", "ports = 5\n[scenario]", "ports", "not an array of tables"),
    "max_cycles_true": ("max_cycles = 40", "max_cycles = true", "run.max_cycles", "not a positive integer"),
    "scenario_name_path": ('name = "cca"\nunits', 'name = "../../evil"\nunits', "scenario.name", "'/'"),
    "probe_newline": ('name = "mid"', 'name = "m\\nid"', "probes[1].name", "'\\n'"),
    "probe_comma": ('name = "mid"', 'name = "m,id"', "probes[1].name", "','"),
    "probe_quote": ('name = "mid"', 'name = "m\\"id"', "probes[1].name", "'\"'"),
    "vessel_empty": ('name = "cca"\nlength', 'name = ""\nlength', "vessels[0].name", "is empty"),
    "vessel_colon": ('name = "cca"\nlength', 'name = "a:b"\nlength', "vessels[0].name", "':'"),
    "table_period_short": ('cca_inlet.dat" }', 'cca_inlet.dat", period = 0.5 }', "ports[0].waveform.period",
                           "does not match the table"),
    "table_period_long": ('cca_inlet.dat" }', 'cca_inlet.dat", period = 2.0 }', "ports[0].waveform.period",
                          "does not match the table"),
    "cells_1e12": ("cell_size = 1.0e-3", "cells = 1000000000000", "vessels", "1e+12 cells"),
    "cell_size_1e-12": ("cell_size = 1.0e-3", "cell_size = 1e-12", "vessels", "TB of working state"),
    "output_dt_1e-12": ("output_dt = 1.0e-3", "output_dt = 1e-12", "run.output_dt", "TB in memory"),
    "end_time_1e9": ("[run]", "[run]\nend_time = 1e9", "run.end_time", "days of CPU"),
    "period_1e9": ("period = 1.1 ", "period = 1e9 ", "run.max_cycles", "days of CPU"),
    "E_1e300": ("E = 700.0e3", "E = 1e300", "vessels[0]", "wave speed"),
    "ten_km_vessel": ("length = 0.126", "length = 10000.0", "vessels", "cells"),
}
# cases whose value is also far outside physiology: the reader would name that first
# (tests/test_plausibility.py); here the cost bound is what is tested
UNPHYSICAL = {"E_1e300", "period_1e9", "ten_km_vessel"}


@pytest.mark.parametrize("case", sorted(CASES))
def test_each_case_is_a_named_error_before_any_work(tmp_path, case, capsys):
    old, new, field, words = CASES[case]
    assert old in CCA_TEXT, case
    path = tmp_path / f"{case}.toml"
    text = CCA_TEXT.split("[[ports]]")[0] if case == "scalar_ports" else CCA_TEXT
    if case in UNPHYSICAL:
        text = text.replace("[scenario]\n", "[scenario]\nallow_unphysical = true\n", 1)
    path.write_text(text.replace(old, new, 1))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"hemo-fmu: error: {path}: {field}: "), err
    assert words in err and "Fix:" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # nothing written


def test_two_junctions_with_one_name_are_refused():
    import tomllib
    from hemo_fmu.scenario import model_from_dict
    data = tomllib.loads((REPO / "scenarios" / "sherwin55.toml").read_text())
    data["junctions"][1]["name"] = data["junctions"][0]["name"]
    with pytest.raises(ScenarioError, match=r"junctions\[1\]\.name: .* is used twice"):
        model_from_dict(data, "two.toml", REPO / "scenarios")


def test_a_non_utf8_scenario_is_named(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(CCA_TEXT.replace('name = "cca"', 'name = "c\xe9a"', 1).encode("latin-1"))
    with pytest.raises(ScenarioError, match=r"file: is not UTF-8 text \(byte 0xe9"):
        load_scenario(path)


def test_a_duplicate_yaml_key_is_refused(tmp_path):
    src = REPO / "scenarios" / "data" / "boileau2015_cca"
    text = (src / "cca.yaml").read_text()
    path = tmp_path / "cca.yaml"
    path.write_text(text.replace("project_name:", "project_name: first\nproject_name:", 1))
    (tmp_path / "cca_inlet.dat").write_text((src / "cca_inlet.dat").read_text())
    with pytest.raises(ScenarioError, match="line 2: key 'project_name' is given twice"):
        load_openbf(path)
    assert load_openbf(src / "cca.yaml").name  # the bundled model itself reads


def test_an_absurd_ssp_experiment_is_refused_with_its_estimate(tmp_path, capsys):
    from hemo_fmu.cosim.ssp import write_ssd
    from support.linear_fmu import build_linear_fmu, oscillator_system
    fmu = build_linear_fmu(tmp_path / "linear.fmu")
    path = write_ssd(oscillator_system(fmu, step=1e-3, stop_time=1e9), tmp_path / "long.ssd")
    assert main(["cosim", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "DefaultExperiment stopTime" in err and "1e+12 macro steps" in err and "Fix:" in err
    assert not (tmp_path / "o").exists()


def test_an_fmu_without_binaries_is_named_before_the_run(tmp_path, capsys):
    import zipfile
    from hemo_fmu.cosim.ssp import write_ssd
    from support.linear_fmu import build_linear_fmu, oscillator_system
    fmu = build_linear_fmu(tmp_path / "linear.fmu")
    stripped = tmp_path / "stripped.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(stripped, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item))
    path = write_ssd(oscillator_system(stripped, step=0.01, stop_time=0.1), tmp_path / "s.ssd")
    assert main(["cosim", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "has no binary for this platform" in err and "no binaries" in err and "Fix:" in err
    assert not (tmp_path / "o").exists()


def test_a_component_name_with_a_dot_is_named(tmp_path):
    from hemo_fmu.cosim.errors import SSPError
    from hemo_fmu.cosim.ssp import write_ssd
    from support.linear_fmu import build_linear_fmu, oscillator_system
    from hemo_fmu.cosim.validate import load_system
    system = oscillator_system(build_linear_fmu(tmp_path / "linear.fmu"), step=0.01, stop_time=0.1)
    system.components[0].name = "x.1"
    for c in system.connections:  # keep the connections pointing at the renamed component
        for end in ("start_element", "end_element"):
            if getattr(c, end, None) == "x":
                setattr(c, end, "x.1")
    with pytest.raises(SSPError, match=r"component 'x.1': the name contains '\.'"):
        load_system(write_ssd(system, tmp_path / "dot.ssd"))
