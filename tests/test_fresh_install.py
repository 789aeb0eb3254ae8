"""A new user's first hour, in a fresh venv outside any checkout: everything `hemo-fmu
scenarios` lists runs by name (issue 25, item 2).

The worktree (its git-tracked and new files, as `pip install .` of a clone sees them) is
pip-installed, not editable, into a temporary venv; HOME and XDG_CACHE_HOME point into the
test's folder; every command runs from a temporary directory with no scenarios/ or fmus/.

Facts asserted:

* the installed package holds the scenarios and their data but no .ssd, and no file of it
  names the checkout's fmus/;
* `hemo-fmu scenarios` lists the scenarios, the openBF models, the systems and the studies,
  from the installed package;
* `run cca` and `run boileau2015_cca` (an openBF model by name) complete;
* `cosim heart_aortic_bifurcation` builds its FMUs and .ssd into $XDG_CACHE_HOME/hemo-fmu (one
  line says so before); a second run reuses them (the same .ssd path, every cache file with
  the same inode and mtime, one line saying so) and gives the same results.csv;
* `study study_heart_ibif` (an SSP base, by name) completes from the same cache entry;
* `scenarios --copy cca D` and `run D/cca.toml` give the probes.csv of `run cca`.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow  # pip installs hemo-fmu and its dependencies into a new venv


def _source_copy(dest: Path) -> Path:
    """The files a clone would hold (tracked, and new ones not ignored), copied: pip builds
    there, never in the worktree."""
    names = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
                           cwd=REPO, capture_output=True, check=True).stdout.decode().split("\0")
    for name in filter(None, names):
        if (REPO / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(REPO / name, dest / name)
    return dest


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """(run(args) -> CompletedProcess in the work folder, the work folder, the cache folder,
    the venv's site-packages)."""
    base = tmp_path_factory.mktemp("fresh_install")
    src = _source_copy(base / "src")
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / ("Scripts" if os.name == "nt" else "bin") / "python"
    install = subprocess.run([str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check",
                              str(src)], capture_output=True, text=True, timeout=1800)
    assert install.returncode == 0, install.stdout + install.stderr
    home, work = base / "home", base / "work"
    home.mkdir()
    work.mkdir()
    env = {k: v for k, v in os.environ.items()
           if k not in ("HEMO_FMU_CACHE", "HEMO_FMU_ROOT", "PYTHONPATH", "VIRTUAL_ENV")}
    env.update(HOME=str(home), XDG_CACHE_HOME=str(home / "xdg"), PATH=f"{python.parent}{os.pathsep}{env['PATH']}")
    exe = python.parent / "hemo-fmu"

    def run(*args, cwd=work):
        return subprocess.run([str(exe), *map(str, args)], cwd=str(cwd), env=env, capture_output=True,
                              text=True, timeout=900)

    site = subprocess.run([str(python), "-c", "import hemo_fmu, pathlib; "
                           "print(pathlib.Path(hemo_fmu.__file__).parent)"], cwd=str(work), env=env,
                          capture_output=True, text=True, check=True).stdout.strip()
    return run, work, home / "xdg" / "hemo-fmu", Path(site)


def _ok(proc):
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc


def _files(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_the_installed_package_carries_no_path_of_a_checkout(fresh):
    _, _, _, package = fresh
    assert not package.is_relative_to(REPO) and "site-packages" in package.parts
    scenarios = package / "scenarios"
    assert (scenarios / "cca.toml").is_file() and (scenarios / "data/boileau2015_cca/cca_inlet.dat").is_file()
    assert not list(scenarios.rglob("*.ssd"))
    assert not [p for p in scenarios.rglob("*") if p.is_file() and b"../fmus" in p.read_bytes()]


def test_scenarios_lists_every_kind_from_the_installed_package(fresh):
    run, work, _, package = fresh
    out = _ok(run("scenarios")).stdout
    assert f"bundled inputs (files in {package / 'scenarios'})" in out
    for name in ("cca", "sherwin55", "boileau2015_cca", "alastruey2007_circle_of_willis",
                 "heart_aortic_bifurcation", "heart_circle_of_willis", "closed_loop", "study_heart_ibif"):
        assert f"  {name} " in out, name
    assert list(work.iterdir()) == []  # listing writes nothing


def test_run_by_name(fresh):
    run, work, _, _ = fresh
    _ok(run("run", "cca", "--out", "r", "--cycles", "2", "--quiet"))
    assert json.loads((work / "r" / "summary.json").read_text())["name"] == "cca"
    _ok(run("run", "boileau2015_cca", "--out", "r_openbf", "--cycles", "1", "--quiet"))
    assert (work / "r_openbf" / "probes.csv").is_file()


def test_cosim_by_name_builds_into_the_cache_once_then_reuses_it(fresh):
    run, work, cache, _ = fresh
    first = _ok(run("cosim", "heart_aortic_bifurcation", "--out", "c", "--quiet"))
    assert (f"hemo-fmu: heart_aortic_bifurcation: building its FMUs (fmu_aortic_bifurcation.fmu, "
            f"heart.fmu, windkessel.fmu) and .ssd into the cache {cache} (once: later runs reuse them)"
            in first.stderr), first.stderr
    ssd = Path(json.loads((work / "c" / "summary.json").read_text())["ssd"])
    assert ssd.is_relative_to(cache / "systems") and ssd.is_file()
    assert len(list((cache / "fmus").iterdir())) == 3
    before = _files(cache)
    second = _ok(run("cosim", "heart_aortic_bifurcation", "--out", "c2", "--quiet"))
    assert (f"hemo-fmu: heart_aortic_bifurcation: its 3 FMUs and .ssd from the cache, built earlier "
            f"({ssd})" in second.stderr), second.stderr
    assert "building" not in second.stderr
    assert _files(cache) == before  # the same entry: not rebuilt, nothing added
    assert Path(json.loads((work / "c2" / "summary.json").read_text())["ssd"]) == ssd
    assert (work / "c2" / "results.csv").read_bytes() == (work / "c" / "results.csv").read_bytes()
    # a study on the bundled system, by name, from the same cache entry
    study = _ok(run("study", "study_heart_ibif", "--out", "s", "--workers", "0", "--no-progress"))
    assert f"its 3 FMUs and .ssd from the cache, built earlier ({ssd})" in study.stderr, study.stderr
    assert _files(cache) == before
    assert (work / "s" / "samples.csv").read_text().count("\n") == 5  # header + the 2 x 2 grid


def test_a_copied_scenario_keeps_its_waveform(fresh):
    run, work, _, _ = fresh
    copied = _ok(run("scenarios", "--copy", "cca", "D"))
    assert copied.stdout.startswith("cca: copied 3 files into D")
    assert (work / "D" / "data" / "boileau2015_cca" / "cca_inlet.dat").is_file()
    _ok(run("run", "D/cca.toml", "--out", "r_copy", "--cycles", "2", "--quiet"))
    if not (work / "r").is_dir():
        _ok(run("run", "cca", "--out", "r", "--cycles", "2", "--quiet"))
    assert (work / "r_copy" / "probes.csv").read_bytes() == (work / "r" / "probes.csv").read_bytes()
