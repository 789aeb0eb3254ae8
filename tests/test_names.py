"""Everything `hemo-fmu scenarios` lists runs by name, and the user cache of the bundled systems.

Facts asserted:

* the cache key is the content: the same tree scenario read from another place gives the same
  key, a changed value, waveform table or hemo-fmu version another one;
* a bundled system is built into the cache once (one line says so before), then reused: the
  same .ssd path, the same files (inode and mtime), one line saying so; systems share FMU
  entries; the .ssd's sources are relative paths into the cache;
* two processes building one entry at once both get the same complete entry; a builder that
  loses the race keeps the winner's entry and leaves no staging folder; a dead builder's
  staging folder is removed, a live one's kept; a changed entry is refused with one line and
  left as it is;
* names resolve as the command line takes them: scenarios, openBF models (by folder name),
  studies, systems (with or without .ssd), a file of that name here wins; load_scenario and
  load_model take bundled names; a study whose base names a bundled system runs it from the cache;
* `hemo-fmu scenarios` lists every kind, and each listed name resolves;
* `scenarios --copy NAME DIR` copies a scenario with its waveform table (the copy gives the
  same model), a study with its base, an openBF model with its inlet, a system as an .ssd with
  its FMUs; a file there that hemo-fmu did not write is refused (exit 2, one line) and nothing
  is written.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hemo_fmu.cli.commands import main
from hemo_fmu.errors import OutputError, ScenarioError
from hemo_fmu.paths import bundled_scenarios_dir, resolve_input
from hemo_fmu.systems import cache
from hemo_fmu.systems.registry import BUNDLED_SYSTEMS, bundled_system

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def root(tmp_path, monkeypatch):
    """A cache of this test's own, and a working directory outside the checkout."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("HEMO_FMU_CACHE", str(folder))
    monkeypatch.delenv("HEMO_FMU_ROOT", raising=False)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    return folder


def _files(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _one_error_line(err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("hemo-fmu: error: ") and ". Fix: " in lines[0], err
    return lines[0]


# ---------------------------------------------------------------------- the key
def test_the_key_is_the_version_the_code_and_the_inputs():
    inputs = {"role": "heart", "file": "heart.fmu"}
    key = cache.content_key("fmu", inputs)
    assert key == cache.content_key("fmu", dict(reversed(list(inputs.items()))))  # key order
    assert len(key) == cache.KEY_DIGITS and int(key, 16) >= 0
    assert cache.content_key("fmu", inputs, version="0.0.0") != key
    assert cache.content_key("fmu", inputs, code="0" * 64) != key
    assert cache.content_key("fmu", {**inputs, "file": "heart2.fmu"}) != key
    assert cache.content_key("system", inputs) != key


def test_the_tree_key_is_its_content_not_its_path(tmp_path, monkeypatch):
    bs = bundled_system("heart_aortic_bifurcation")
    plan = cache.fmu_plan(bs)
    # the same scenario in another checkout's scenarios/: the same key
    other = tmp_path / "other" / "scenarios"
    other.mkdir(parents=True)
    text = (bundled_scenarios_dir() / bs.tree_scenario).read_text()
    (other / bs.tree_scenario).write_text(text)
    monkeypatch.setenv("HEMO_FMU_ROOT", str(other.parent))
    assert cache.fmu_plan(bs) == plan
    # one value changed: another tree key, the same heart and Windkessel keys
    (other / bs.tree_scenario).write_text(_scale_first_r2(text))
    new = cache.fmu_plan(bs)
    assert new["tree"][1] != plan["tree"][1]
    assert new["heart"] == plan["heart"] and new["windkessel"] == plan["windkessel"]
    assert cache.system_key(bs, new) != cache.system_key(bs, plan)
    assert cache.system_key(bs, plan, cycles=3) != cache.system_key(bs, plan)


def _scale_first_r2(text):
    lines = text.splitlines(keepends=True)
    for k, line in enumerate(lines):
        if line.startswith("R2 = "):
            value = float(line.split("=")[1].split("#")[0])
            lines[k] = f"R2 = {value * 1.01!r}\n"
            return "".join(lines)
    raise AssertionError("no R2 line")


def test_a_waveform_table_is_part_of_the_model_key_its_path_is_not(tmp_path):
    from hemo_fmu.catalog import copy_bundled
    from hemo_fmu.scenario import load_scenario
    bundled = cache.model_inputs(load_scenario(bundled_scenarios_dir() / "cca.toml"))
    copy_bundled("cca", tmp_path / "copy")
    assert cache.model_inputs(load_scenario(tmp_path / "copy" / "cca.toml")) == bundled
    table = tmp_path / "copy" / "data" / "boileau2015_cca" / "cca_inlet.dat"
    rows = table.read_text().splitlines()
    k = next(i for i, r in enumerate(rows) if r.strip() and not r.lstrip().startswith("#"))
    t, q = rows[k].split()[:2]
    rows[k] = f"{t} {float(q) * 1.5 + 1e-7!r}"
    table.write_text("\n".join(rows) + "\n")
    assert cache.model_inputs(load_scenario(tmp_path / "copy" / "cca.toml")) != bundled


# ---------------------------------------------------------------------- build once, then reuse
def test_a_system_is_built_once_then_reused_as_it_is(root):
    said = []
    ssd = cache.cached_system("heart_aortic_bifurcation", report=said.append)
    assert len(said) == 1 and said[0].startswith("heart_aortic_bifurcation: building its FMUs")
    assert ssd.is_file() and ssd.is_relative_to(root / "systems")
    before = _files(root)
    assert len([f for f in before if f.endswith(".fmu")]) == 3
    again = []
    assert cache.cached_system("heart_aortic_bifurcation", report=again.append) == ssd
    assert again == [f"heart_aortic_bifurcation: its 3 FMUs and .ssd from the cache, built earlier ({ssd})"]
    assert _files(root) == before  # not rebuilt: the same files, inodes and mtimes
    # every source is a relative path to an FMU entry of the cache
    from hemo_fmu.cosim.ssp import read_ssd
    system = read_ssd(ssd)
    for comp in system.components:
        assert not Path(comp.source).is_absolute() and comp.source.startswith("../../fmus/")
        assert Path(comp.path).resolve().is_relative_to(root / "fmus") and Path(comp.path).is_file()
    record = json.loads((ssd.parent / "entry.json").read_text())
    assert record["kind"] == "system" and record["key"] == ssd.parent.name
    assert not list(root.rglob(".*.building-*"))


def test_systems_share_their_fmu_entries(root):
    first = cache.cached_system("heart_aortic_bifurcation", report=None)
    said = []
    loop = cache.cached_system("closed_loop", report=said.append)
    # only the venous return is new
    assert said == [f"closed_loop: building its FMUs (venous_return.fmu) and .ssd into the cache {root} "
                    "(once: later runs reuse them)"]
    from hemo_fmu.cosim.ssp import read_ssd
    a = {c.name: Path(c.path).resolve() for c in read_ssd(first).components}
    b = {c.name: Path(c.path).resolve() for c in read_ssd(loop).components}
    assert {k: b[k] for k in a} == a
    assert len(list((root / "fmus").iterdir())) == 4


def test_cosim_by_name_from_any_directory(root, capsys):
    assert main(["cosim", "heart_aortic_bifurcation", "--out", "c", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "heart_aortic_bifurcation: building its FMUs" in err
    summary = json.loads(Path("c/summary.json").read_text())
    assert summary["status"] == "complete" and summary["system"] == "heart_aortic_bifurcation"
    assert Path(summary["ssd"]).is_relative_to(root / "systems") and summary["stop_time_s"] == 8.0
    before = _files(root)
    assert main(["cosim", "heart_aortic_bifurcation.ssd", "--out", "c2", "--quiet"]) == 0
    assert "from the cache, built earlier" in capsys.readouterr().err
    assert _files(root) == before
    assert Path("c2/results.csv").read_bytes() == Path("c/results.csv").read_bytes()


def test_two_processes_building_one_entry_at_once_both_get_it(root):
    script = ("import sys; from hemo_fmu.systems.cache import cached_system; "
              "print(cached_system('heart_aortic_bifurcation', report=None))")
    env = dict(os.environ, HEMO_FMU_CACHE=str(root))
    procs = [subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    paths = {out.strip() for out, _ in outs}
    assert len(paths) == 1
    assert len(list((root / "fmus").iterdir())) == 3 and len(list((root / "systems").iterdir())) == 1
    assert not list(root.rglob(".*.building-*"))
    assert cache._entry_problem(Path(paths.pop()).parent, "heart_aortic_bifurcation.ssd") is None


def test_a_builder_that_loses_the_race_uses_the_winners_entry(tmp_path):
    from hemo_fmu.outputs import write_output_file
    parent = tmp_path / "fmus"

    def theirs(folder):
        write_output_file(folder / "a.txt", "copy", data=b"theirs")

    def ours(folder):
        write_output_file(folder / "a.txt", "copy", data=b"ours")
        cache._publish(parent, "k", "a.txt", theirs, {"who": "them"})  # renamed in first

    path = cache._publish(parent, "k", "a.txt", ours, {"who": "us"})
    assert path == parent / "k" / "a.txt" and path.read_bytes() == b"theirs"
    assert json.loads((parent / "k" / "entry.json").read_text()) == {"who": "them"}
    assert sorted(p.name for p in parent.iterdir()) == ["k"]  # our staging folder is gone


def test_a_dead_builders_staging_folder_is_removed_a_live_ones_kept(tmp_path):
    from hemo_fmu import owner
    parent = tmp_path / "fmus"
    dead, live = parent / ".k.building-1-dead", parent / ".k.building-2-live"
    for folder, who in ((dead, {"pid": 2**22 + 12345, "host": owner.host(), "start": 1}),
                        (live, owner.me())):
        folder.mkdir(parents=True)
        (folder / "owner.json").write_text(json.dumps(who))
    unknown = parent / ".x.building-3-unknown"
    unknown.mkdir()
    (unknown / "notes.txt").write_text("keep")
    cache._clean_dead_staging(parent)
    assert not dead.exists() and live.is_dir() and (unknown / "notes.txt").read_text() == "keep"


def test_a_changed_entry_is_refused_and_left_as_it_is(root, capsys):
    ssd = cache.cached_system("heart_aortic_bifurcation", report=None)
    heart = next((root / "fmus").glob("*/heart.fmu"))
    heart.write_bytes(heart.read_bytes() + b"x")
    with pytest.raises(OutputError, match="heart.fmu was changed after hemo-fmu wrote it"):
        cache.cached_system("heart_aortic_bifurcation", report=None)
    assert main(["cosim", "heart_aortic_bifurcation", "--out", "c", "--quiet"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert f"Fix: remove the folder {heart.parent}" in line
    assert heart.read_bytes().endswith(b"x") and ssd.is_file() and not Path("c").exists()


# ---------------------------------------------------------------------- names
def test_bundled_names_resolve_and_a_file_here_wins(root):
    assert resolve_input("cca") == bundled_scenarios_dir() / "cca.toml"
    yaml = (".toml", ".yaml", ".yml")
    assert resolve_input("boileau2015_cca", yaml) == bundled_scenarios_dir() / "data/boileau2015_cca/cca.yaml"
    assert resolve_input("data/boileau2015_cca/cca.yaml", yaml) == \
        bundled_scenarios_dir() / "data/boileau2015_cca/cca.yaml"
    assert resolve_input("cca", yaml) == bundled_scenarios_dir() / "cca.toml"  # the TOML's name
    with pytest.raises(ScenarioError, match="not the name of a bundled file.*boileau2015_cca"):
        resolve_input("no_such_model", yaml)
    assert resolve_input("cca.toml") == bundled_scenarios_dir() / "cca.toml"
    Path("cca.toml").write_text("# mine\n")  # a file of the name given, here, wins
    assert resolve_input("cca.toml") == Path("cca.toml")
    assert cache.bundled_system_name("heart_aortic_bifurcation") == "heart_aortic_bifurcation"
    assert cache.bundled_system_name("closed_loop.ssd") == "closed_loop"
    assert cache.bundled_system_name("somewhere/closed_loop.ssd") is None
    assert cache.bundled_system_name("cca") is None
    Path("closed_loop.ssd").write_text("<mine/>")
    assert cache.bundled_system_name("closed_loop.ssd") is None  # the user's file
    assert cache.resolve_system("closed_loop.ssd") == Path("closed_loop.ssd")


def test_load_scenario_and_load_model_take_bundled_names(root):
    from hemo_fmu import load_model, load_scenario
    assert load_scenario("cca").name == "cca"
    assert load_model("cca").name == "cca"
    assert len(load_model("boileau2015_ibif").vessels) == 3
    with pytest.raises(ScenarioError, match="`hemo-fmu scenarios` lists them"):
        load_scenario("no_such_scenario")


def test_an_unknown_system_name_is_one_line_before_anything_runs(root, capsys):
    assert main(["cosim", "heart_aortic", "--out", "c"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "heart_aortic: system: does not exist here and is not the name of a bundled system" in line
    assert "heart_aortic_bifurcation" in line
    assert not Path("c").exists() and not root.exists()


def test_a_study_base_naming_a_bundled_system_runs_it_from_the_cache(root, tmp_path):
    from hemo_fmu.study.spec import load_study, study_base
    study = load_study(resolve_input("study_heart_ibif"))
    assert study.runner == "ssp" and study.base.is_relative_to(root / "systems")
    assert study.base == cache.cached_system("heart_aortic_bifurcation", report=None)
    assert study_base("heart_aortic_bifurcation.ssd", tmp_path) == study.base
    (tmp_path / "heart_aortic_bifurcation.ssd").write_text("<mine/>")
    assert study_base("heart_aortic_bifurcation.ssd", tmp_path) == tmp_path / "heart_aortic_bifurcation.ssd"
    assert study_base("cca.toml", bundled_scenarios_dir()) == bundled_scenarios_dir() / "cca.toml"


def test_scenarios_lists_every_kind_and_each_name_resolves(root, capsys):
    from hemo_fmu.catalog import bundled_items
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for title in ("scenarios (hemo-fmu run NAME", "openBF models (hemo-fmu run NAME",
                  "co-simulation systems (hemo-fmu cosim NAME", "parameter studies (hemo-fmu study NAME"):
        assert title in out
    items = bundled_items()
    assert {i.name for i in items if i.kind == "openbf"} == {
        "boileau2015_cca", "boileau2015_ibif", "boileau2015_adan56", "alastruey2007_circle_of_willis"}
    assert {i.name for i in items if i.kind == "system"} == set(BUNDLED_SYSTEMS)
    for i in items:
        assert f"  {i.name} " in out
        if i.kind == "system":
            assert cache.bundled_system_name(i.name) == i.name
        else:
            assert resolve_input(i.name, (".toml", ".yaml", ".yml")) == i.path


# ---------------------------------------------------------------------- --copy
def test_copy_a_scenario_with_its_waveform_and_run_it_elsewhere(root, tmp_path, capsys, monkeypatch):
    from hemo_fmu.scenario import load_scenario
    assert main(["scenarios", "--copy", "cca", "D"]) == 0
    assert capsys.readouterr().out.startswith("cca: copied 3 files into D (cca.toml, "
                                              "data/boileau2015_cca/cca_inlet.dat, ")
    d = Path("D").resolve()
    assert (d / "cca.toml").read_bytes() == (bundled_scenarios_dir() / "cca.toml").read_bytes()
    assert (d / "data/boileau2015_cca/cca_inlet.dat").is_file()
    assert (d / "data/LICENSE_openBF_Apache-2.0.txt").is_file()
    monkeypatch.chdir(tmp_path)  # the copy runs from anywhere and is the same model
    assert cache.model_inputs(load_scenario(d / "cca.toml")) == \
        cache.model_inputs(load_scenario(bundled_scenarios_dir() / "cca.toml"))
    assert main(["run", str(d / "cca.toml"), "--out", "r", "--cycles", "1", "--quiet"]) == 0
    assert main(["scenarios", "--copy", "cca", str(d)]) == 0  # our own copy: replaced


def test_copy_refuses_a_file_it_did_not_write_and_writes_nothing(root, capsys):
    Path("D/data").mkdir(parents=True)
    licence = Path("D/data/LICENSE_openBF_Apache-2.0.txt")
    licence.write_text("mine")
    assert main(["scenarios", "--copy", "cca", "D"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "--copy D/data/LICENSE_openBF_Apache-2.0.txt: exists and hemo-fmu has no record of writing it" in line
    assert licence.read_text() == "mine" and sorted(os.listdir("D")) == ["data"]
    assert os.listdir("D/data") == ["LICENSE_openBF_Apache-2.0.txt"]
    assert main(["scenarios", "--copy", "no_such_thing", "E"]) == 2
    assert "is not the name of a bundled input" in _one_error_line(capsys.readouterr().err)
    assert not Path("E").exists()


def test_copy_a_study_an_openbf_model_and_a_system(root, tmp_path):
    from hemo_fmu.catalog import copy_bundled
    from hemo_fmu.cosim.validate import load_system
    from hemo_fmu.load import load_model
    from hemo_fmu.study.spec import load_study
    written = copy_bundled("study_cca", "S")
    assert [w.relative_to(Path("S")).as_posix() for w in written][:3] == [
        "study_cca.toml", "cca.toml", "data/boileau2015_cca/cca_inlet.dat"]
    assert load_study("S/study_cca.toml").base == Path("S/cca.toml").resolve()
    copy_bundled("study_heart_ibif", "S2")  # its base is a system by name: runs from the cache
    assert load_study("S2/study_heart_ibif.toml").base.is_relative_to(root / "systems")
    copy_bundled("boileau2015_cca", "Y")
    assert sorted(p.name for p in Path("Y").iterdir() if not p.name.startswith(".")) == [
        "LICENSE_openBF_Apache-2.0.txt", "cca.yaml", "cca_inlet.dat"]
    assert load_model("Y/cca.yaml").name == load_model("boileau2015_cca").name
    copy_bundled("heart_aortic_bifurcation", "H")
    system = load_system("H/heart_aortic_bifurcation.ssd")
    sources = sorted(c.source for c in system.system.components)
    assert sources[0] == "fmus/fmu_aortic_bifurcation.fmu" and all(s.startswith("fmus/") for s in sources)
    # the copies are the cache's FMUs
    for fmu in Path("H/fmus").glob("*.fmu"):
        assert fmu.read_bytes() == next((root / "fmus").glob(f"*/{fmu.name}")).read_bytes()
    shutil.rmtree("H")


def test_load_study_takes_bundled_names(root):
    from hemo_fmu.study.spec import load_study
    study = load_study("study_cca")
    assert study.name == "study_cca" and study.base == (bundled_scenarios_dir() / "cca.toml").resolve()


def test_an_unwritable_cache_is_one_line(tmp_path, monkeypatch, capsys):
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    monkeypatch.setenv("HEMO_FMU_CACHE", str(blocked / "cache"))
    monkeypatch.chdir(tmp_path)
    assert main(["cosim", "closed_loop", "--out", "c", "--quiet"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert f"the user cache {blocked / 'cache' / 'fmus'}: cannot be written" in line
    assert "Fix: set HEMO_FMU_CACHE" in line and blocked.read_text() == "not a folder"
