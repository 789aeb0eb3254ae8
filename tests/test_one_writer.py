"""One writer per output folder (issue 25, item 1), with real processes.

`run`, `cosim`, `study` and `build --all` hold the lock ``.DIR.lock`` beside their output for
the whole command.  Each race here starts a first command, waits until its lock records it,
stops it (SIGSTOP: it stays alive, holding the lock, for as long as the test needs, so no
assertion depends on how fast anything runs), starts a second writer into the same folder
and checks that it is refused with exit 2 and one line naming the first's pid, having
written nothing; the first then continues and its result is complete and unmixed.  A lock
whose process is dead (or whose pid now belongs to another process) is taken over with a
note; the lock is gone after a normal exit, an error exit, Ctrl-C and SIGTERM.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hemo_fmu import lock, owner
from hemo_fmu.manifest import file_is_ours
from hemo_fmu.outputs import check_output_dir

HEMO = [sys.executable, "-m", "hemo_fmu"]
FMU_NAMES = ["heart.fmu", "windkessel.fmu", "venous_return.fmu", "fmu_aortic_bifurcation.fmu",
             "fmu_circle_of_willis.fmu"]


def _cli(args, cwd, check=True):
    done = subprocess.run(HEMO + [str(a) for a in args], cwd=cwd, capture_output=True, text=True,
                          timeout=600)
    if check:
        assert done.returncode == 0, done.stderr
    return done


@pytest.fixture(scope="module")
def systems(tmp_path_factory):
    """FMUs built by `hemo-fmu build --all -o`, and the .ssd of two systems that use them."""
    root = tmp_path_factory.mktemp("systems")
    _cli(["build", "--all", "-o", root / "fmus"], root)
    for name, ssd in (("heart_circle_of_willis", "cow.ssd"), ("heart_aortic_bifurcation", "ibif.ssd")):
        _cli(["ssp", name, "-o", root / ssd, "--fmu-dir", root / "fmus"], root)
    return root


class Proc:
    """A hemo-fmu command in its own process; its output in files (never a full pipe)."""

    def __init__(self, args, cwd, logs):
        logs.mkdir(exist_ok=True)
        n = len(list(logs.glob("*.err")))
        self.err_path, self.out_path = logs / f"{n}.err", logs / f"{n}.out"
        with open(self.out_path, "w") as out, open(self.err_path, "w") as err:
            self.p = subprocess.Popen(HEMO + [str(a) for a in args], cwd=cwd, stdout=out, stderr=err)
        self.pid = self.p.pid

    @property
    def err(self):
        return self.err_path.read_text()

    @property
    def out(self):
        return self.out_path.read_text()

    def wait_until(self, condition):
        """Poll ``condition()`` while the process runs (it must become true before it ends)."""
        while not condition():
            if self.p.poll() is not None:
                pytest.fail(f"the command ended (exit {self.p.returncode}) before the awaited "
                            f"state:\n{self.err}")
            time.sleep(0.002)

    def stop(self):
        os.kill(self.pid, signal.SIGSTOP)

    def cont(self):
        os.kill(self.pid, signal.SIGCONT)

    def wait(self):
        try:
            return self.p.wait(timeout=600)
        finally:
            if self.p.poll() is None:
                self.p.kill()

    def kill(self):
        if self.p.poll() is None:
            os.kill(self.pid, signal.SIGCONT)
            self.p.kill()
            self.p.wait()


def _holds(out, proc):
    """Does ``proc`` hold the lock of ``out`` (the lock file records its pid)?"""
    try:
        return json.loads(lock.lock_path(out).read_text()).get("pid") == proc.pid
    except (OSError, ValueError):
        return False


def _tree(folder: Path):
    """Every file and folder under ``folder``: {relative path: sha256 or "dir"}."""
    found = {}
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder).as_posix()
        found[rel] = "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return found


def _one_line(err):
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    return lines[0]


# ---------------------------------------------------------------------- the commands
def _commands(systems, work):
    """{command: (first writer's args, second writer's args, output, option, check of the
    first's finished result)} with every output under ``work``."""
    out = work / "x"

    def cosim_result():
        check_output_dir(out, "cosim")  # exactly the files its manifest lists, each unchanged
        summary = json.loads((out / "summary.json").read_text())
        assert summary["system"] == "heart_circle_of_willis" and summary["status"] == "complete"
        header = (out / "results.csv").read_text().splitlines()[0]
        assert "wk_33." in header and "wk_1." not in header  # the circle's signals, not the bifurcation's
        assert summary["rows_written"] == len((out / "results.csv").read_text().splitlines()) - 1

    def run_result():
        check_output_dir(out, "run")
        summary = json.loads((out / "summary.json").read_text())
        assert Path(summary["scenario"]).name == "circle_of_willis.toml"
        assert summary["status"] == "complete"

    def study_result():
        check_output_dir(out, "study")
        rows = (out / "samples.csv").read_text().splitlines()
        assert len(rows) == 1 + 4  # study_cca's 4 samples, each once

    def build_result():
        assert sorted(p.name for p in out.glob("*.fmu")) == sorted(FMU_NAMES)
        for name in FMU_NAMES:
            assert file_is_ours(out / name) is None  # each FMU is the one its record names

    return {
        "cosim": (["cosim", systems / "cow.ssd", "--out", out],
                  ["cosim", systems / "ibif.ssd", "--out", out, "--quiet"], out, "--out", cosim_result),
        "run": (["run", "circle_of_willis", "--out", out, "--quiet"],
                ["run", "cca", "--out", out, "--quiet"], out, "--out", run_result),
        "study": (["study", "study_cca", "--out", out, "--workers", "0"],
                  ["study", "study_cca", "--out", out, "--workers", "0"], out, "--out", study_result),
        "build": (["build", "--all", "-o", out], ["build", "--all", "-o", out], out, "-o", build_result),
    }


COMMAND_WORDS = {"cosim": "hemo-fmu cosim", "run": "hemo-fmu run", "study": "hemo-fmu study",
                 "build": "hemo-fmu build --all"}


@pytest.mark.parametrize("command", ["cosim", "run", "study", "build"])
def test_a_second_writer_is_refused_before_it_writes_and_the_first_finishes_unmixed(
        systems, tmp_path, command):
    work = tmp_path / "work"
    work.mkdir()
    first_args, second_args, out, option, check_result = _commands(systems, work)[command]
    first = Proc(first_args, work, tmp_path / "logs")
    try:
        if command == "cosim":  # mid-run: results.csv is being streamed into out
            first.wait_until(lambda: _holds(out, first) and (out / "results.csv").is_file())
        else:
            first.wait_until(lambda: _holds(out, first))
        first.stop()
        before = _tree(work)
        second = Proc(second_args, work, tmp_path / "logs")
        assert second.wait() == 2
        line = _one_line(second.err)
        m = re.fullmatch(rf"hemo-fmu: error: {option} {re.escape(str(out))}: another "
                         rf"{re.escape(COMMAND_WORDS[command])} \(pid {first.pid}, started "
                         r"(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d)\) is writing there\. Fix: wait for it, or "
                         rf"give another {option}", line)
        assert m, line
        assert second.out == ""
        assert _tree(work) == before  # the second wrote nothing, anywhere
        first.cont()
        assert first.wait() == 0, first.err
    finally:
        first.kill()
    check_result()
    assert not lock.lock_path(out).exists()  # released at the end
    assert not [p.name for p in work.iterdir() if p.name.startswith(".x.")]  # nothing left beside


def test_the_first_check_failing_on_the_others_half_written_folder_still_names_the_other(
        systems, tmp_path):
    """A cosim streams into DIR: its folder (manifest "writing", results.csv growing) is not
    a finished result, and the second writer is told about the first, not about the folder."""
    out = tmp_path / "x"
    first = Proc(["cosim", systems / "cow.ssd", "--out", out, "--quiet"], tmp_path, tmp_path / "logs")
    try:
        first.wait_until(lambda: _holds(out, first) and (out / "results.csv").is_file())
        first.stop()
        for args in (["cosim", systems / "ibif.ssd"], ["run", "cca"], ["study", "study_cca"]):
            second = Proc(args + ["--out", out], tmp_path, tmp_path / "logs")
            assert second.wait() == 2
            assert f"another hemo-fmu cosim (pid {first.pid}, started " in _one_line(second.err)
        first.cont()
        assert first.wait() == 0
    finally:
        first.kill()


# ---------------------------------------------------------------------- stale locks
def _dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _plant(out, held):
    path = lock.lock_path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(held))


@pytest.mark.parametrize("command", ["cosim", "run", "study", "build"])
def test_a_dead_writers_lock_is_taken_over_with_a_note(systems, tmp_path, command):
    work = tmp_path / "work"
    work.mkdir()
    args, _, out, option, check_result = _commands(systems, work)[command]
    if command == "cosim":
        args = ["cosim", systems / "ibif.ssd", "--out", out]  # the short system
        check_result = lambda: check_output_dir(out, "cosim")  # noqa: E731
    dead = _dead_pid()
    _plant(out, {"pid": dead, "host": owner.host(), "start": None, "command": "hemo-fmu cosim",
                 "since": "2020-01-31T14:02:11+0000"})
    done = _cli(args, work)
    note = (f"hemo-fmu: note: {option} {out}: took over the lock of hemo-fmu cosim (pid {dead}, "
            "started 2020-01-31 14:02:11), which is no longer running")
    assert done.stderr.splitlines().count(note) == 1, done.stderr
    check_result()
    assert not lock.lock_path(out).exists()


def test_a_lock_whose_pid_now_belongs_to_another_process_is_taken_over(tmp_path):
    """The pid alone is not the owner: the recorded process start time must match too."""
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    try:
        start = owner.process_start(other.pid)
        if start is None:
            pytest.skip("no /proc start times here")
        out = tmp_path / "x"
        _plant(out, {"pid": other.pid, "host": owner.host(), "start": start + 1,
                     "command": "hemo-fmu run", "since": "2020-01-31T14:02:11+0000"})
        done = _cli(["run", "cca", "--out", out, "--quiet"], tmp_path)
        assert f"took over the lock of hemo-fmu run (pid {other.pid}, " in done.stderr
        assert not lock.lock_path(out).exists()
        # the same pid with its true start time is alive: refused
        _plant(out, {"pid": other.pid, "host": owner.host(), "start": start,
                     "command": "hemo-fmu run", "since": "2020-01-31T14:02:11+0000"})
        done = _cli(["run", "cca", "--out", out, "--quiet"], tmp_path, check=False)
        assert done.returncode == 2
        assert f"another hemo-fmu run (pid {other.pid}, started 2020-01-31 14:02:11)" in _one_line(done.stderr)
        assert lock.lock_path(out).exists()  # the other's lock is left alone
    finally:
        other.kill()
        other.wait()


# ---------------------------------------------------------------------- released on every exit
def test_the_lock_is_gone_after_an_error_exit(systems, tmp_path):
    out = tmp_path / "x"
    # exit 1: a run that did not converge where --require-converged asked it to
    done = _cli(["run", "cca", "--out", out, "--quiet", "--cycles", "1", "--require-converged"],
                tmp_path, check=False)
    assert done.returncode == 1 and not lock.lock_path(out).exists()
    # exit 2, found under the lock: a bad option of run, a file that is no system, a bad study
    done = _cli(["run", "cca", "--out", tmp_path / "y", "--threads", "999"], tmp_path, check=False)
    assert done.returncode == 2 and not lock.lock_path(tmp_path / "y").exists()
    assert not (tmp_path / "y").exists()
    done = _cli(["cosim", tmp_path / "none.ssd", "--out", tmp_path / "z"], tmp_path, check=False)
    assert done.returncode == 2 and not lock.lock_path(tmp_path / "z").exists()
    bad = tmp_path / "bad_study.toml"
    bad.write_text('[study]\nname = "bad"\nbase = "cca.toml"\ndesign = "nonsense"\n')
    done = _cli(["study", bad, "--out", tmp_path / "s", "--workers", "0"], tmp_path, check=False)
    assert done.returncode == 2 and not lock.lock_path(tmp_path / "s").exists()
    # build --all refused by a user's file of an FMU's name: kept, and the lock released
    fmus = tmp_path / "fmus"
    fmus.mkdir()
    (fmus / "heart.fmu").write_text("mine\n")
    done = _cli(["build", "--all", "-o", fmus], tmp_path, check=False)
    assert done.returncode == 2 and "heart.fmu" in _one_line(done.stderr)
    assert (fmus / "heart.fmu").read_text() == "mine\n"
    assert not lock.lock_path(fmus).exists()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.endswith(".lock")) == []


@pytest.mark.parametrize("command,sig", [("cosim", signal.SIGINT), ("cosim", signal.SIGTERM),
                                         ("run", signal.SIGINT), ("study", signal.SIGINT),
                                         ("build", signal.SIGINT)])
def test_the_lock_is_gone_after_an_interrupt(systems, tmp_path, command, sig):
    work = tmp_path / "work"
    work.mkdir()
    args, _, out, _, _ = _commands(systems, work)[command]
    proc = Proc(args, work, tmp_path / "logs")
    try:
        if command == "cosim":  # its loop runs (the progress bar's first line is written)
            proc.wait_until(lambda: _holds(out, proc) and "/4000 " in proc.err)
        else:
            proc.wait_until(lambda: _holds(out, proc))
        proc.stop()  # the signal is delivered when it continues: while it holds the lock
        os.kill(proc.pid, sig)
        proc.cont()
        assert proc.wait() == 130, proc.err
    finally:
        proc.kill()
    last = [line for line in proc.err.splitlines() if line.strip()][-1]
    assert last.startswith("hemo-fmu: interrupted"), proc.err  # one line saying what was kept
    assert not lock.lock_path(out).exists()
    if command == "cosim":  # what ran is kept, marked as interrupted
        check_output_dir(out, "cosim")
        assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
