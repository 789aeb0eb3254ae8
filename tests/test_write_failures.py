"""Writes the system refuses (disk full, EFBIG, a read-only file system) and a Ctrl-C while
figures are drawn: one line in the house form, the right exit code, no traceback, and on
disk the earlier complete result (or the converged run), never a summary still "running".

The faults are simulated by patching the write functions (matplotlib's savefig, the file
results.csv is streamed to) and the plotting function; nothing depends on wall-clock time.
"""
from __future__ import annotations

import errno
import json
from pathlib import Path

import pytest
from matplotlib.figure import Figure

from hemo_fmu import manifest as mf
from hemo_fmu.cli import main

REPO = Path(__file__).resolve().parents[1]
CCA = REPO / "scenarios" / "cca.toml"
REFUSALS = [(errno.ENOSPC, "the disk is full"), (errno.EFBIG, "the file is too large"),
            (errno.EROFS, "the file system is read-only")]


def _one_error_line(err: str) -> str:
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.startswith("hemo-fmu: ")]
    assert len(lines) == 1, err
    assert lines[0].startswith("hemo-fmu: error: ") and ". Fix: " in lines[0], err
    return lines[0]


def _files(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def _run(out, *extra):
    return main(["run", str(CCA), "--out", str(out), "--quiet", "--cycles", "2", *extra])


# ---------------------------------------------------------------------- run --plot
@pytest.mark.parametrize("code, words", REFUSALS)
def test_run_plot_on_a_refusing_disk_keeps_the_earlier_result(tmp_path, monkeypatch, capsys, code, words):
    out = tmp_path / "res"
    assert _run(out) == 0
    before = _files(out)
    capsys.readouterr()

    def savefig(self, fname, **kw):
        Path(fname).write_bytes(b"\x89PNG half")  # part of the file reached the disk
        raise OSError(code, "refused")
    monkeypatch.setattr(Figure, "savefig", savefig)
    assert _run(out, "--plot") == 1  # a failure while running, not bad input
    line = _one_error_line(capsys.readouterr().err)
    assert "probes.png: cannot be written" in line and words in line
    assert _files(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no staging folder, no lock


def test_ctrl_c_while_drawing_keeps_the_converged_run(tmp_path, monkeypatch, capsys):
    out = tmp_path / "res"
    real = Figure.savefig

    def interrupted(self, fname, **kw):  # probes.png is drawn; Ctrl-C in space_time.png's write
        if "space_time" not in Path(fname).name:
            return real(self, fname, **kw)
        Path(fname).write_bytes(b"\x89PNG half")
        raise KeyboardInterrupt
    monkeypatch.setattr(Figure, "savefig", interrupted)
    assert _run(out, "--plot") == 130
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert [line for line in err.splitlines() if line.startswith("hemo-fmu: ")] == [
        f"hemo-fmu: interrupted while drawing: space_time.png left out; the run's probes.csv and "
        f"summary.json are in {out} (rerun with --plot for the figures)"]
    assert sorted(p.name for p in out.iterdir()) == [mf.MANIFEST, "probes.csv", "probes.png", "summary.json"]
    assert json.loads((out / "summary.json").read_text())["status"] == "complete"
    assert mf.ours(out, "run")[1] is None  # a result of ours: the next run may replace it
    monkeypatch.undo()
    assert _run(out, "--plot") == 0 and (out / "probes.png").stat().st_size > 1000


def test_ctrl_c_in_the_plotting_function_keeps_the_run(tmp_path, monkeypatch, capsys):
    import hemo_fmu.plots

    def plot_probes(*a, **kw):
        raise KeyboardInterrupt
    monkeypatch.setattr(hemo_fmu.plots, "plot_probes", plot_probes)
    out = tmp_path / "res"
    assert _run(out, "--plot") == 130
    assert "probes.png, space_time.png left out" in capsys.readouterr().err
    assert (out / "probes.csv").is_file() and not (out / "probes.png").exists()


# ---------------------------------------------------------------------- cosim
@pytest.fixture(scope="module")
def linear_fmu(tmp_path_factory):
    from support.linear_fmu import build_linear_fmu
    return build_linear_fmu(tmp_path_factory.mktemp("write_fmus") / "linear.fmu")


def _osc(linear_fmu, tmp_path):
    from hemo_fmu.cosim import write_ssd
    from support.linear_fmu import oscillator_system
    return write_ssd(oscillator_system(linear_fmu, step=0.01, stop_time=1.0), tmp_path / "osc.ssd")


class _RefusingFile:
    """A results.csv whose writes reach the disk until ``after`` bytes, then are refused."""

    def __init__(self, fh, code, after):
        self.fh, self.code, self.left = fh, code, after

    def write(self, data):
        if len(data) > self.left:
            raise OSError(self.code, "refused")
        self.left -= len(data)
        return self.fh.write(data)

    def __getattr__(self, name):
        return getattr(self.fh, name)


def _refuse_results_csv(monkeypatch, code, after=50):
    real = open

    def fake_open(path, mode="r", *a, **kw):
        fh = real(path, mode, *a, **kw)
        writing = Path(path).name == "results.csv" and "w" in mode
        return _RefusingFile(fh, code, after) if writing else fh
    monkeypatch.setattr(mf, "open", fake_open, raising=False)


def _summary(folder):
    return json.loads((folder / "summary.json").read_text())


@pytest.mark.parametrize("code, words", REFUSALS)
def test_cosim_on_a_refusing_disk_keeps_the_earlier_result(linear_fmu, tmp_path, monkeypatch, capsys,
                                                            code, words):
    ssd, out = _osc(linear_fmu, tmp_path), tmp_path / "co"
    assert main(["cosim", str(ssd), "--out", str(out), "--quiet"]) == 0
    before = _files(out)
    capsys.readouterr()
    _refuse_results_csv(monkeypatch, code)
    assert main(["cosim", str(ssd), "--out", str(out), "--quiet"]) == 1
    line = _one_error_line(capsys.readouterr().err)
    assert "results.csv: cannot be written" in line and words in line
    assert f"the earlier result in {out} is kept" in line
    assert _files(out) == before
    failed = _summary(tmp_path / "co.failed")
    assert failed["status"] == "failed" and failed["complete"] is False
    assert "cannot be written" in failed["error"]["message"]
    monkeypatch.undo()
    # the failed folder is a finished result of ours: the next failure may replace it
    assert mf.ours(tmp_path / "co.failed", "cosim")[1] is None


def test_a_cosim_that_fails_to_write_its_first_result_says_failed(linear_fmu, tmp_path, monkeypatch, capsys):
    ssd, out = _osc(linear_fmu, tmp_path), tmp_path / "co"
    _refuse_results_csv(monkeypatch, errno.ENOSPC, after=0)  # not even the header fits
    assert main(["cosim", str(ssd), "--out", str(out), "--quiet"]) == 1
    assert "the disk is full" in _one_error_line(capsys.readouterr().err)
    assert _summary(out)["status"] == "failed"


def test_any_exception_in_the_stream_ends_with_a_failed_summary(linear_fmu, tmp_path, monkeypatch):
    import hemo_fmu.cosim.run as run

    def broken(*a, **kw):
        raise RuntimeError("a bug in the summary")
    monkeypatch.setattr(run, "_finish_summary", broken)
    out = tmp_path / "co"
    with pytest.raises(RuntimeError):
        run.run_cosim(_osc(linear_fmu, tmp_path), out)
    summary = _summary(out)
    assert summary["status"] == "failed" and summary["error"]["message"] == "a bug in the summary"


def test_a_summary_the_disk_refuses_is_not_left_running(linear_fmu, tmp_path, monkeypatch):
    import hemo_fmu.cosim.run as run
    out = tmp_path / "co"
    calls = {"n": 0}
    real = run._write_summary

    def summary_then_full(man, summary):  # the first ("running") summary fits, nothing after
        calls["n"] += 1
        if calls["n"] > 1:
            raise mf.write_error(out / "summary.json", OSError(errno.ENOSPC, "full"))
        real(man, summary)
    monkeypatch.setattr(run, "_write_summary", summary_then_full)
    with pytest.raises(mf.WriteError):
        run.run_cosim(_osc(linear_fmu, tmp_path), out)
    assert not (out / "summary.json").exists()  # rather no summary than one saying "running"
    assert (out / "results.csv").is_file()
