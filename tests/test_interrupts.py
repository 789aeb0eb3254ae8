"""Ctrl-C (SIGINT) and SIGTERM end every command cleanly: what was complete is on disk,
one line says so, exit code 130, no traceback.  A SIGKILL of a co-simulation leaves the
rows written so far and a summary that says the run is not complete.

Each test starts the real command in a subprocess and sends the signal once the command
has reported progress on stderr (no sleeps: the signal follows what the run says).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hemo_fmu.cosim.ssp import write_ssd
from support.linear_fmu import build_linear_fmu, oscillator_system

pytestmark = pytest.mark.slow  # every test runs a command in a subprocess and signals it

REPO = Path(__file__).resolve().parents[1]
CCA = REPO / "scenarios" / "cca.toml"


def _never_converging_cca(tmp_path) -> Path:
    """The CCA scenario with a tolerance no run reaches, so it runs until stopped."""
    text = CCA.read_text()
    text = text.replace("max_cycles = 40", "max_cycles = 100000").replace("tolerance = 0.1 ", "tolerance = 1e-300 ")
    inlet = (CCA.parent / "data/boileau2015_cca/cca_inlet.dat").as_posix()
    text = text.replace('file = "data/boileau2015_cca/cca_inlet.dat"', f'file = "{inlet}"')
    path = tmp_path / "cca_forever.toml"
    path.write_text(text)
    return path


def _as_in_a_terminal():
    """SIGINT at its default, as for a command in a terminal's foreground: a test run started
    in the background of a script inherits SIGINT ignored (POSIX shells ignore it for
    background jobs), and Python then installs no KeyboardInterrupt for it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(args, cwd):
    return subprocess.Popen([sys.executable, "-m", "hemo_fmu", *args], cwd=str(cwd), text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=_as_in_a_terminal)


def _wait_for(proc, words, limit=400):
    """Read stderr lines until one contains ``words``; returns the lines read."""
    lines = []
    for _ in range(limit):
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if words in line:
            return lines
    proc.kill()
    raise AssertionError(f"the command never printed {words!r}:\n{''.join(lines)}")


def _finish(proc, sig, group=False):
    (os.killpg if group else os.kill)(proc.pid, sig)
    out, err = proc.communicate(timeout=120)
    return proc.returncode, out, err


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_run_keeps_the_completed_cycles(tmp_path, sig):
    scenario = _never_converging_cca(tmp_path)
    proc = _start(["run", str(scenario), "--out", "res"], tmp_path)
    _wait_for(proc, "1/100000 ")  # the first cycle is complete
    _wait_for(proc, "/100000 ")  # and more (a line every 5 s when stderr is not a terminal)
    code, out, err = _finish(proc, sig, group=sig == signal.SIGINT)
    assert code == 130, err
    assert "Traceback" not in err
    assert "interrupted" in err and "written to res" in err
    summary = json.loads((tmp_path / "res" / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["complete"] is False
    assert summary["cycles_run"] >= 2 and summary["converged"] is False
    rows = (tmp_path / "res" / "probes.csv").read_text().splitlines()
    assert rows[0].startswith("t,inlet:P") and len(rows) == 1 + 1101  # one whole cycle, 1 ms apart


@pytest.fixture(scope="module")
def long_system(tmp_path_factory):
    """The linear oscillator test system run for far longer than any test waits."""
    folder = tmp_path_factory.mktemp("long_cosim")
    fmu = build_linear_fmu(folder / "linear.fmu")
    return write_ssd(oscillator_system(fmu, step=0.01, stop_time=2.0e4), folder / "long.ssd")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_cosim_is_interrupted_not_failed(tmp_path, long_system, sig):
    proc = _start(["cosim", str(long_system), "--out", "co"], tmp_path)
    _wait_for(proc, "/2000000 ")  # the first progress line
    code, out, err = _finish(proc, sig, group=sig == signal.SIGINT)
    assert code == 130, err
    assert "Traceback" not in err and "failed" not in err
    summary = json.loads((tmp_path / "co" / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["complete"] is False
    rows = (tmp_path / "co" / "results.csv").read_text().splitlines()
    assert rows[0].startswith("t,")
    assert len(rows) - 1 == summary["rows_written"] > 1000
    assert float(rows[-1].split(",")[0]) == pytest.approx(summary["end_time_s"])


def test_a_killed_cosim_leaves_its_rows_and_a_dead_running_summary(tmp_path, long_system):
    proc = _start(["cosim", str(long_system), "--out", "co"], tmp_path)
    _wait_for(proc, "/2000000 ")
    csv = tmp_path / "co" / "results.csv"
    for _ in range(600):  # rows reach the file within a second of wall time; wait for them
        if len(csv.read_text().splitlines()) > 1:
            break
        time.sleep(0.1)
    proc.kill()
    proc.communicate(timeout=60)
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("t,") and len(rows) > 1
    summary = json.loads((tmp_path / "co" / "summary.json").read_text())
    assert summary["status"] == "running" and summary["complete"] is False
    assert summary["pid"] == proc.pid  # a reader sees that this process is gone


def test_study_stops_with_one_line_and_keeps_its_samples(tmp_path):
    study = tmp_path / "many.toml"
    study.write_text(f'''[study]
name = "many"
base = "{CCA.as_posix()}"
design = "lhs"
samples = 400
seed = 1

[[parameters]]
name = "stiffness"
type = "E"
vessels = ["cca"]
distribution = {{ kind = "uniform", low = 0.8, high = 1.25 }}
''')
    proc = _start(["study", str(study), "--out", "st", "--workers", "2"], tmp_path)
    _wait_for(proc, "samples  ")  # the first progress line after the cluster started
    _wait_for(proc, "samples  ")  # and the next: samples have finished
    code, out, err = _finish(proc, signal.SIGINT, group=True)  # as Ctrl-C in a terminal
    assert code == 130, err
    assert "Traceback" not in err and "Error" not in err, err
    assert [line for line in err.splitlines() if "interrupted" in line] == [
        "hemo-fmu: interrupted; finished samples are kept in st: run the same command again to resume"]
    assert len(list((tmp_path / "st" / "samples").glob("*.npz"))) >= 1


def test_a_killed_run_leaves_the_previous_result_untouched(tmp_path):
    from hemo_fmu.cli import main
    previous = tmp_path / "res"
    assert main(["run", str(CCA), "--out", str(previous), "--quiet", "--cycles", "2"]) == 0
    before = {p.name: p.read_bytes() for p in previous.iterdir()}
    proc = _start(["run", str(_never_converging_cca(tmp_path)), "--out", "res"], tmp_path)
    _wait_for(proc, "1/100000 ")
    proc.kill()  # SIGKILL: no handler runs
    proc.communicate(timeout=60)
    assert {p.name: p.read_bytes() for p in previous.iterdir()} == before
    # a SIGKILL leaves the run's lock (its pid now dead), and nothing else; the next run
    # into res takes the stale lock over
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".res")) == [".res.lock"]
    assert main(["run", str(CCA), "--out", str(previous), "--quiet", "--cycles", "2"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".res")) == []


def test_a_killed_cosim_keeps_the_previous_result_beside_and_the_next_run_cleans_it(tmp_path, long_system):
    from hemo_fmu.outputs import clean_leftovers
    proc = _start(["cosim", str(long_system), "--out", "co"], tmp_path)
    _wait_for(proc, "/2000000 ")
    code, _, _ = _finish(proc, signal.SIGINT, group=True)
    assert code == 130
    first = (tmp_path / "co" / "results.csv").read_bytes()
    proc = _start(["cosim", str(long_system), "--out", "co"], tmp_path)
    _wait_for(proc, "/2000000 ")
    proc.kill()
    proc.communicate(timeout=60)
    aside = [p for p in tmp_path.iterdir() if p.name.startswith(".co.old-")]
    assert len(aside) == 1 and (aside[0] / "results.csv").read_bytes() == first  # not lost
    clean_leftovers(tmp_path / "co")  # what the next cosim into co does first
    assert not aside[0].exists() and (tmp_path / "co" / "summary.json").exists()
