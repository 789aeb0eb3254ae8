"""hemo-fmu never deletes or overwrites what it did not write, and refuses before any work.

Each case hands a subcommand an output path holding a user's data and checks the exit code
(2), the named error, and that the user's file is byte-for-byte still there.
"""
from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from hemo_fmu import manifest as mf
from hemo_fmu import outputs
from hemo_fmu.cli import main
from hemo_fmu.outputs import (MARKER, OutputError, check_output_dir, clean_leftovers, new_partial,
                               open_manifest, swap_in)

REPO = Path(__file__).resolve().parents[1]
CCA = REPO / "scenarios" / "cca.toml"
USER_TEXT = "my notes, not a result\n"


def _user_file(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    f = folder / "notes.txt"
    f.write_text(USER_TEXT)
    return f


def _cli(args, cwd):
    return subprocess.run([sys.executable, "-m", "hemo_fmu", *args], capture_output=True, text=True,
                          timeout=300, cwd=str(cwd))


def test_out_dot_in_a_git_checkout_is_refused_and_nothing_is_touched(tmp_path):
    checkout = tmp_path / "checkout"
    checkout.mkdir()
    subprocess.run(["git", "init", "-q", str(checkout)], check=True)
    mine = _user_file(checkout)
    before = sorted(p.name for p in checkout.rglob("*"))
    proc = _cli(["run", str(CCA), "--out", ".", "--quiet"], checkout)
    assert proc.returncode == 2, proc.stderr
    assert "--out .: is the working directory" in proc.stderr and "Fix:" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert mine.read_text() == USER_TEXT
    assert sorted(p.name for p in checkout.rglob("*")) == before  # .git and all untouched
    assert not any(p.name.startswith(".") and "partial" in p.name for p in tmp_path.iterdir())


@pytest.mark.parametrize("command", ["run", "cosim", "study"])
def test_every_subcommand_refuses_a_folder_with_a_users_file(tmp_path, command, monkeypatch):
    monkeypatch.chdir(tmp_path)
    mine = _user_file(tmp_path / "data")
    inputs = {"run": str(CCA), "cosim": str(REPO / "scenarios" / "heart_aortic_bifurcation.ssd"),
              "study": str(REPO / "scenarios" / "study_cca.toml")}
    assert main([command, inputs[command], "--out", "data"]) == 2
    assert mine.read_text() == USER_TEXT and sorted(os.listdir("data")) == ["notes.txt"]


@pytest.mark.parametrize("where", ["file", "home", "checkout", "parent_of_cwd"])
def test_run_refuses_dangerous_places(tmp_path, monkeypatch, where, capsys):
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    work = home / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    mine = _user_file(work)
    target = {"file": str(mine), "home": "~", "parent_of_cwd": "..", "checkout": str(tmp_path / "co")}[where]
    if where == "checkout":
        (tmp_path / "co" / ".git").mkdir(parents=True)
    assert main(["run", str(CCA), "--out", target, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hemo-fmu: error: --out ") and "Fix:" in err
    assert mine.read_text() == USER_TEXT


def test_a_previous_result_is_replaced_with_umask_permissions(tmp_path, monkeypatch):
    out = tmp_path / "res"
    old_mask = os.umask(0o022)
    try:
        assert main(["run", str(CCA), "--out", str(out), "--quiet", "--cycles", "2"]) == 0
        first = json.loads((out / "summary.json").read_text())
        assert main(["run", str(CCA), "--out", str(out), "--quiet", "--cycles", "3"]) == 0
    finally:
        os.umask(old_mask)
    assert json.loads((out / "summary.json").read_text())["cycles_run"] == 3 != first["cycles_run"]
    assert stat.S_IMODE(out.stat().st_mode) == 0o755  # not mkdtemp's 0700
    assert json.loads((out / MARKER).read_text())["kind"] == "run"
    assert [p.name for p in tmp_path.iterdir()] == ["res"]  # no partial or old folder left


def test_a_result_of_another_kind_is_refused(tmp_path):
    out = tmp_path / "r"
    open_manifest(out, "cosim").finish()
    with pytest.raises(OutputError, match="holds a `hemo-fmu cosim` result, not a `hemo-fmu run` result"):
        check_output_dir(out, "run")


def test_a_kill_between_the_two_renames_keeps_the_old_result(tmp_path, monkeypatch):
    out = tmp_path / "res"
    old = open_manifest(out, "run")
    old.write("summary.json", b"old")
    old.finish()
    new = new_partial(out, "run")
    new.write("summary.json", b"new")
    new.finish()
    real_replace = os.replace
    calls = []

    def killed_after_first_rename(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise KeyboardInterrupt  # the process dies here: old renamed aside, new not yet in
        real_replace(src, dst)

    monkeypatch.setattr(outputs.os, "replace", killed_after_first_rename)
    with pytest.raises(KeyboardInterrupt):
        swap_in(new, out)
    monkeypatch.setattr(outputs.os, "replace", real_replace)
    assert not out.exists()
    lines = clean_leftovers(out)  # what the next run into the same place does first
    assert (out / "summary.json").read_text() == "old"
    assert any("restored" in line for line in lines)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


def test_leftovers_without_our_marker_are_never_removed(tmp_path):
    out = tmp_path / "res"
    foreign = tmp_path / ".res.partial-mine"
    mine = _user_file(foreign)
    ours = new_partial(out, "run").folder
    clean_leftovers(out, "run")
    assert mine.read_text() == USER_TEXT and not ours.exists()


def test_build_refuses_to_overwrite_a_file_it_did_not_write(tmp_path, capsys):
    target = tmp_path / "heart.fmu"
    target.write_text(USER_TEXT)
    assert main(["build", str(CCA), "-o", str(target)]) == 2
    assert "hemo-fmu has no record of writing it" in capsys.readouterr().err
    assert target.read_text() == USER_TEXT
    folder = tmp_path / "fmus"
    _user_file(folder)
    (folder / "windkessel.fmu").write_text(USER_TEXT)
    assert main(["build", "--all", "-o", str(folder)]) == 2
    assert (folder / "windkessel.fmu").read_text() == USER_TEXT
    assert sorted(os.listdir(folder)) == ["notes.txt", "windkessel.fmu"]  # none built: all or none


def test_ssp_refuses_to_overwrite_a_file_it_did_not_write(tmp_path, capsys):
    target = tmp_path / "system.ssd"
    target.write_text(USER_TEXT)
    assert main(["ssp", "heart_aortic_bifurcation", "-o", str(target)]) == 2
    assert "hemo-fmu has no record of writing it" in capsys.readouterr().err
    assert target.read_text() == USER_TEXT


@pytest.mark.parametrize("command,path,says", [
    ("build", "scenarios/data/boileau2015_cca/cca.yaml", "this is an openBF YAML model; `hemo-fmu build` takes a TOML scenario"),
    ("cosim", "scenarios/cca.toml", "this is a TOML scenario"),
    ("study", "scenarios/cca.toml", "this is a TOML scenario"),
    ("run", "scenarios/heart_aortic_bifurcation.ssd", "this is an SSP system"),
    ("run", "scenarios/study_cca.toml", "this is a study file"),
])
def test_the_wrong_file_type_is_named_as_such(tmp_path, command, path, says, capsys):
    args = [command, str(REPO / path)] + ([] if command == "build" else ["--out", str(tmp_path / "o")])
    assert main(args) == 2
    err = capsys.readouterr().err
    assert says in err and "Fix:" in err, err
    assert not (tmp_path / "o").exists()


def test_a_bundled_scenario_runs_by_name_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "cca", "--out", "r", "--quiet", "--cycles", "2"]) == 0
    assert json.loads(Path("r/summary.json").read_text())["name"] == "cca"


def test_scenarios_lists_the_bundled_files(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in ("cca", "sherwin55", "study_cca", "heart_aortic_bifurcation"):
        assert f"  {name} " in out


def test_version_and_help_with_examples(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.startswith("hemo-fmu ")
    for command in ("run", "build", "cosim", "ssp", "study", "scenarios"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        assert f"examples:\n  hemo-fmu {command}" in capsys.readouterr().out, command


@pytest.mark.parametrize("command", [["build", "--all", "-o", "."], ["ssp", "--all", "-o", "."]])
def test_collections_of_files_are_not_written_into_the_working_directory(tmp_path, monkeypatch, command, capsys):
    monkeypatch.chdir(tmp_path)
    _user_file(tmp_path)
    assert main(command) == 2
    assert "is the working directory" in capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == ["notes.txt"]


def test_folders_that_look_like_results_are_not_taken_for_one(tmp_path):
    """No guessing from file names (the old KNOWN_FILES rule): without a manifest that lists
    exactly its content, a folder holding summary.json and friends is the user's."""
    run = tmp_path / "run"
    run.mkdir()
    for name in ("probes.csv", "summary.json", "probes.png"):
        (run / name).write_text("x")
    with pytest.raises(OutputError, match="holds files hemo-fmu did not write"):
        check_output_dir(run, "run")
    study = tmp_path / "study"
    (study / "samples").mkdir(parents=True)
    for name in ("study.json", "samples.csv", "hist_mid.png"):
        (study / name).write_text("x")
    with pytest.raises(OutputError, match="holds files hemo-fmu did not write"):
        check_output_dir(study, "study")


def test_build_all_writes_every_fmu_into_fmus_of_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["build", "--all"]) == 0
    assert sorted(os.listdir(tmp_path)) == ["fmus"]  # no staging folder left beside it
    fmus = ["heart.fmu", "windkessel.fmu", "venous_return.fmu", "fmu_aortic_bifurcation.fmu",
            "fmu_circle_of_willis.fmu"]
    # each FMU and its record (.NAME.hemo-fmu: size and sha256), nothing else
    assert sorted(os.listdir(tmp_path / "fmus")) == sorted(fmus + [f".{n}.hemo-fmu" for n in fmus])
    assert all(mf.file_is_ours(tmp_path / "fmus" / n) is None for n in fmus)


@pytest.mark.slow
def test_the_wheel_carries_the_bundled_scenarios(tmp_path):
    """What `pip install .` installs: the scenarios and their data files are package data."""
    import zipfile
    files = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True,
                           check=True).stdout.split()
    src = tmp_path / "src_copy"
    for name in files:
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        (src / name).write_bytes((REPO / name).read_bytes())
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path / "dist"),
                    str(src)], check=True, capture_output=True, timeout=600)
    wheel = next((tmp_path / "dist").glob("hemo_fmu-*.whl"))
    zf = zipfile.ZipFile(wheel)
    names = set(zf.namelist())
    for rel in ("cca.toml", "sherwin55.toml", "study_cca.toml", "study_heart_ibif.toml",
                "data/boileau2015_cca/cca_inlet.dat", "data/alastruey2007_circle_of_willis/circle_of_willis.yaml"):
        assert f"hemo_fmu/scenarios/{rel}" in names, rel
    # no .ssd (their FMU sources point at the checkout's fmus/: an installed hemo-fmu writes a
    # bundled system's .ssd into the user cache), and no installed file names that folder
    scenarios = [n for n in names if n.startswith("hemo_fmu/scenarios/")]
    assert not [n for n in scenarios if n.endswith(".ssd")]
    assert not [n for n in scenarios if b"../fmus" in zf.read(n)]


def test_remove_ours_deletes_only_what_hemo_fmu_wrote(tmp_path):
    """The one function every result deletion goes through refuses a folder of the user's,
    one with a copied manifest, and one with a file beside ours."""
    from hemo_fmu.outputs import remove_ours

    user = tmp_path / "user"
    user.mkdir()
    (user / "notes.txt").write_text("keep")
    assert remove_ours(user, "run") is False and (user / "notes.txt").read_text() == "keep"
    ours = tmp_path / "ours"
    m = open_manifest(ours, "run")
    m.write("probes.csv", b"t\n")
    m.finish()
    (user / MARKER).write_bytes((ours / MARKER).read_bytes())  # a copied manifest
    assert remove_ours(user, "run") is False and (user / "notes.txt").read_text() == "keep"
    (ours / "mine.txt").write_text("keep")
    assert remove_ours(ours, "run") is False and (ours / "probes.csv").exists()
    (ours / "mine.txt").unlink()
    assert remove_ours(ours, "run") is True and not ours.exists()
