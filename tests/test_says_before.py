"""Nothing silent for more than 2 s (issue 25, item 3): each step that can take seconds says
what it does on stderr *before* it starts.

Each command runs in its own process with the function doing the slow work wrapped so that
it writes a marker line ``@@work NAME`` on stderr when it is entered; the announcement must
come before the marker in the stream (order, not time).  --quiet (cosim) and --no-progress
(study) leave the announcements out.
"""
from __future__ import annotations

import subprocess
import sys

import pytest

HEMO = [sys.executable, "-m", "hemo_fmu"]
SPY = r'''
import functools, importlib, sys
def spy(modname, attr):
    owner = importlib.import_module(modname)
    *path, name = attr.split(".")
    for part in path:
        owner = getattr(owner, part)
    real = getattr(owner, name)
    @functools.wraps(real)
    def entered(*args, **kwargs):
        sys.stderr.write(f"@@work {modname}.{attr}\n")
        sys.stderr.flush()
        return real(*args, **kwargs)
    setattr(owner, name, entered)
for target in sys.argv[1].split(","):
    spy(*target.split(":"))
sys.argv = ["hemo-fmu"] + sys.argv[2:]
from hemo_fmu.cli import console_main
sys.exit(console_main())
'''


def _spied(targets, args, cwd, code=0):
    """Run ``hemo-fmu ARGS`` with each "module:attribute" in ``targets`` marking its entry;
    returns the stderr lines."""
    done = subprocess.run([sys.executable, "-c", SPY, ",".join(targets)] + [str(a) for a in args],
                          cwd=cwd, capture_output=True, text=True, timeout=600)
    assert done.returncode == code, done.stderr
    return done.stderr.splitlines()


def _before(lines, said, marker):
    """``said`` (a line's start) is one line, and it comes before the line ``@@work marker``."""
    said_at = [k for k, line in enumerate(lines) if line.startswith(said)]
    work_at = [k for k, line in enumerate(lines) if line == f"@@work {marker}"]
    assert len(said_at) == 1 and work_at, "\n".join(lines)
    assert said_at[0] < work_at[0], "\n".join(lines)
    return said_at[0]


def test_build_all_says_what_it_builds_before_the_first_fmu(tmp_path):
    out = tmp_path / "fmus"
    lines = _spied(["hemo_fmu.fmu.build:build_heart"], ["build", "--all", "-o", out], tmp_path)
    _before(lines, f"hemo-fmu: building 5 FMUs into {out} (native, FMI 2.0): heart, windkessel, "
                   "venous_return, fmu_aortic_bifurcation, fmu_circle_of_willis",
            "hemo_fmu.fmu.build.build_heart")


def test_build_says_what_it_builds_before_it_starts(tmp_path):
    out = tmp_path / "tree.fmu"
    lines = _spied(["hemo_fmu.fmu.build:build_fmu"], ["build", "fmu_aortic_bifurcation", "-o", out], tmp_path)
    _before(lines, f"hemo-fmu: building {out} from ", "hemo_fmu.fmu.build.build_fmu")


def test_ssp_says_each_step_before_it_starts(tmp_path):
    fmus, ssd = tmp_path / "fmus", tmp_path / "ibif.ssd"
    fmus.mkdir()
    lines = _spied(["hemo_fmu.systems.bundled:build_fmus", "hemo_fmu.systems.bundled:write_ssp",
                    "hemo_fmu.systems.bundled:write_ssp_archive"],
                   ["ssp", "heart_aortic_bifurcation", "-o", ssd, "--fmu-dir", fmus, "--build"], tmp_path)
    a = _before(lines, f"hemo-fmu: heart_aortic_bifurcation: building 3 FMUs into {fmus} (native): ",
                "hemo_fmu.systems.bundled.build_fmus")
    b = _before(lines, f"hemo-fmu: heart_aortic_bifurcation: writing {ssd} ", "hemo_fmu.systems.bundled.write_ssp")
    c = _before(lines, f"hemo-fmu: heart_aortic_bifurcation: writing the archive {fmus / 'heart_aortic_bifurcation.ssp'} ",
                "hemo_fmu.systems.bundled.write_ssp_archive")
    assert a < b < c
    # the archive's announcement comes after the .ssd is written (not all at the start)
    assert lines.index("@@work hemo_fmu.systems.bundled.write_ssp") < c


def test_cosim_says_it_loads_the_fmus_before_it_instantiates_them(ibif, tmp_path):
    target = ["hemo_fmu.cosim.master:Master.__init__"]
    lines = _spied(target, ["cosim", ibif, "--out", tmp_path / "c"], tmp_path)
    _before(lines, "heart_aortic_bifurcation: 8000 macro steps of 0.001 s, 4 FMUs; estimated ",
            "hemo_fmu.cosim.master.Master.__init__")
    _before(lines, "heart_aortic_bifurcation: loading 4 FMUs (unpack, instantiate, initialise)",
            "hemo_fmu.cosim.master.Master.__init__")
    quiet = _spied(target, ["cosim", ibif, "--out", tmp_path / "q", "--quiet"], tmp_path)
    assert quiet == ["@@work hemo_fmu.cosim.master.Master.__init__"]


def test_study_says_it_starts_a_dask_cluster_before_it_does(tmp_path):
    target = ["distributed:LocalCluster"]
    args = ["study", "study_cca", "--workers", "1", "--max-samples", "1"]
    lines = _spied(target, args + ["--out", tmp_path / "s"], tmp_path, code=1)  # 1: samples remain
    _before(lines, "study study_cca: starting a local Dask cluster of 1 worker process",
            "distributed.LocalCluster")
    quiet = _spied(target, args + ["--out", tmp_path / "q", "--no-progress"], tmp_path, code=1)
    assert quiet == ["@@work distributed.LocalCluster"]
