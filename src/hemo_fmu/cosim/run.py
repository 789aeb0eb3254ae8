"""``run_cosim``: validate a system, run it, write results.csv and summary.json (and a PNG).

Output directory (new, empty or exactly an earlier ``cosim`` result, as its manifest lists
it; nothing is touched when validation fails; one ``cosim`` at a time holds its lock).  An
earlier result is renamed aside while the new run streams into a fresh folder; once the new
one is written the old one's files are deleted, except after a failed run: then the earlier
result is put back and the failed one kept in ``DIR.failed`` (when that is free or an
earlier failed result).  The manifest ``.hemo-fmu-output`` records every file written, with
its size and sha256 (results.csv's prefix at each heartbeat while running):

* ``results.csv``: ``t`` [s] and every connected output (plus the master's
  ``Record`` extras and the tree FMUs' probe outputs; ``record`` patterns choose
  instead, cosim/record.py), one column each named ``<component>.<variable>``, in
  the FMUs' units (SI), full double precision.  The header is written first and
  rows are appended as they come, flushed at least every second of wall time
  and every 1000 rows, so a run that stops (or is killed) keeps what it computed.
* ``summary.json``: what ran (system, settings, FMUs), whether it completed
  (``complete``; ``status`` = running | complete | failed | interrupted,
  ``error`` with the component, time and FMU log of a failure), wall times
  (initialization, loop, inside fmi2DoStep per component, and the master's
  share of the loop), iteration counts, and per-signal min/max/mean (over the
  last ``period`` when the master settings give one).  It is written before
  the first step (status "running", the run's ``pid`` and a ``heartbeat``
  time rewritten every 5 s) and rewritten at the end; a summary still
  "running" whose pid is gone belongs to a killed run.  Ctrl-C or SIGTERM ends
  the run at the next output point with status "interrupted".
* ``fmu_logs/<component>.log``: the messages each FMU logged (only if any).
* ``results.png`` with ``plot=True``: pressures [mmHg] and flows [mL/s] of the system's
  signals; ``probes.png`` (``probes_2.png``, ...) the tree's probes as ``hemo-fmu run``
  draws them (named after their vessels, each row of flows on its own scale).
"""
from __future__ import annotations

import io
import json
import math
import os
import signal
import sys
import threading
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..checks import pressure_warning
from ..errors import HemoError
from ..progress import checked as checked_progress
from ..progress import count
from ..progress import close as close_progress
from .errors import CosimError, FMUFailure
from .master import Master
from .validate import ValidatedSystem, load_system
from ..units import MMHG

RESULT_FILES = ("results.csv", "summary.json", "results.png")
# the in-memory copy of the results (summary statistics, plot, the returned table) never
# exceeds this; results.csv holds every row regardless
MEMORY_BUDGET = 256e6  # bytes
HEARTBEAT_EVERY = 5.0  # s of wall time between rewrites of summary.json while running


@dataclass
class CosimResult:
    """What ``run_cosim`` returns: the recorded table and the summary."""
    columns: list  # "t" then "<component>.<variable>"
    data: np.ndarray  # (rows, columns)
    summary: dict
    out_dir: Path | None
    logs: dict = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        return self.data[:, 0]

    def __getitem__(self, name) -> np.ndarray:
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"no signal {name!r}; signals: {', '.join(self.columns[1:])}") from None

    @property
    def complete(self) -> bool:
        return bool(self.summary.get("complete"))


class _Writer:
    """Streams every output row to results.csv (header first; flushed at least every
    ``flush_every`` s of wall time and every ``flush_rows`` rows) and keeps a copy in memory
    for the summary, the plot and the returned result, within ``memory_budget`` bytes: when the
    copy is full, every second kept row is dropped and from then on only every second
    incoming row is kept (results.csv always has every row)."""

    def __init__(self, manifest, columns, n_rows, n_real, n_int, flush_every=1.0, flush_rows=1000,
                 memory_budget=MEMORY_BUDGET, heartbeat=None, pick_real=None, pick_int=None):
        self.columns = columns
        self.n_real, self.n_int = n_real, n_int
        # the recorded signals' slots in the master's buffers (None: the first n_real / n_int)
        self.pick_real = slice(0, n_real) if pick_real is None else np.asarray(pick_real, dtype=np.intp)
        self.pick_int = slice(0, n_int) if pick_int is None else np.asarray(pick_int, dtype=np.intp)
        row_bytes = 8 * (1 + max(n_real, 1)) + 4 * max(n_int, 1)
        capacity = max(16, min(n_rows, int(memory_budget // row_bytes)))
        self.t = np.full(capacity, np.nan)
        self.r = np.full((capacity, max(n_real, 1)), np.nan)
        self.i = np.zeros((capacity, max(n_int, 1)), dtype=np.int32)
        self.n = 0  # rows kept in memory
        self.keep_every = 1  # in-memory decimation factor (1: every row)
        self.seen = 0  # rows received
        self.fh = None
        self.flush_every, self.flush_rows = flush_every, flush_rows
        self.pending = []  # rows not yet written to results.csv
        self.heartbeat = heartbeat
        self._last = _time.perf_counter()
        self.t_write = 0.0  # wall time spent formatting and writing rows
        if manifest is not None:  # results.csv's size and hash are known as it grows
            self.fh = manifest.appender("results.csv")
            self.fh.write(",".join(columns) + "\n")
            self.fh.flush()

    def row(self, t, y_real, y_int):
        self._keep(t, y_real, y_int)
        if INTERRUPT.requested:  # after the row is kept: the results end at the last step done
            raise KeyboardInterrupt  # raised here, in the master, never inside an FMU's code

    def _keep(self, t, y_real, y_int):
        if self.fh is not None:
            self.pending.append(np.concatenate(([t], y_real[self.pick_real], y_int[self.pick_int])))
            if len(self.pending) >= self.flush_rows or _time.perf_counter() - self._last >= self.flush_every:
                self.flush()
        seen, self.seen = self.seen, self.seen + 1
        if seen % self.keep_every:
            return
        if self.n == self.t.shape[0]:  # the memory budget is reached: halve the kept rows
            half = slice(0, self.n, 2)
            k = len(range(*half.indices(self.n)))
            self.t[:k], self.r[:k], self.i[:k] = self.t[half], self.r[half], self.i[half]
            self.n, self.keep_every = k, self.keep_every * 2
            if seen % self.keep_every:
                return
        k = self.n
        self.t[k] = t
        if self.n_real:
            self.r[k] = y_real[self.pick_real]
        if self.n_int:
            self.i[k] = y_int[self.pick_int]
        self.n = k + 1

    @property
    def data(self) -> np.ndarray:
        """(rows, columns): t, the Real signals, the Integer/Boolean ones (buffer order)."""
        n = self.n
        parts = [self.t[:n, None]]
        if self.n_real:
            parts.append(self.r[:n, :self.n_real])
        if self.n_int:
            parts.append(self.i[:n, :self.n_int].astype(float))
        return np.hstack(parts)

    def flush(self):
        if self.fh is None:
            return
        w0 = _time.perf_counter()
        if self.pending:
            text = io.StringIO()
            np.savetxt(text, np.vstack(self.pending), delimiter=",", fmt="%.17g")
            self.fh.write(text.getvalue())
            self.pending = []
        self.fh.flush()
        if self.heartbeat is not None:
            self.heartbeat()
        self._last = _time.perf_counter()
        self.t_write += self._last - w0

    def close(self):
        if self.fh is not None and not self.fh.failed:  # (after a refused write: no retry)
            self.flush()
        if self.fh is not None:
            self.fh.close()


class _InterruptFlag:
    """SIGINT/SIGTERM during a co-simulation only set this flag; the master's recorder raises
    KeyboardInterrupt at the next output point.  A KeyboardInterrupt raised asynchronously
    could land inside an FMU's Python code (pythonfmu runs it in this interpreter) and come
    back as an FMU failure."""

    def __init__(self):
        self.requested = False
        self._saved = None

    def _handler(self, signum, frame):
        if self.requested:  # a second Ctrl-C: stop now
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self):
        self.requested = False
        if threading.current_thread() is threading.main_thread():
            self._saved = {s: signal.signal(s, self._handler) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc):
        for s, h in (self._saved or {}).items():
            signal.signal(s, h)
        self._saved = None
        return False


INTERRUPT = _InterruptFlag()


class CosimInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM stopped the co-simulation; the results so far are written."""

    def __init__(self, out_dir, end_time):
        super().__init__(f"interrupted at t = {end_time:.6g} s")
        self.out_dir, self.end_time = out_dir, end_time


def run_cosim(ssd_path, out_dir, plot=False, progress=None,
              system: ValidatedSystem | None = None, record=None, tree_models=None) -> CosimResult:
    """Run the SSP system ``ssd_path`` and write its results into ``out_dir`` (None: write nothing).

    Validation (every named SSPError) happens before any FMU is loaded or any file is
    written.  An FMU failure raises FMUFailure after the partial results and the summary
    (``complete: false``) are written.  ``progress``: None (or False) for none, or a
    ``hemo_fmu.progress.Progress``, called as ``progress(done, total, None)`` after every
    macro step (the command line passes its progress bar); this function prints nothing.
    ``record``: glob patterns over ``<component>.<variable>`` choosing results.csv's columns
    (None: the connected outputs, the Record extras and the tree FMUs' probes; record.py).
    ``tree_models``: {component: Model} naming the tree FMUs' probes after their vessels in
    summary.json and the figures (the command line passes systems.probe_models.tree_models).
    """
    if out_dir is None:
        return _run_cosim(ssd_path, None, plot, progress, system, record, tree_models)
    from ..outputs import check_output_dir, writing
    # one writer per output, for the whole run (a second writer is refused naming this one)
    with writing(out_dir, "hemo-fmu cosim", lambda: check_output_dir(out_dir, "cosim")):
        return _run_cosim(ssd_path, out_dir, plot, progress, system, record, tree_models)


def _run_cosim(ssd_path, out_dir, plot, progress, system, record=None, tree_models=None):
    from .record import choose_recording, with_recording
    from ..outputs import check_output_dir
    out = check_output_dir(out_dir, "cosim") if out_dir is not None else None
    vsys = system if system is not None else load_system(ssd_path)
    s = vsys.system
    check_experiment(vsys, ssd_path)
    chosen = choose_recording(vsys, record, ssd_path)  # a pattern matching nothing: refused here
    vsys = with_recording(vsys, chosen)  # (in order: the columns are the same on every run)
    recorded = set(chosen)
    bar = checked_progress(progress, "run_cosim")
    master = Master(vsys)
    # recorded columns: reals first, then integers/booleans, in the order of the master's buffers
    sig_r = sorted((g for g in master.signals if g.type == "Real" and g.name in recorded), key=lambda g: g.index)
    sig_i = sorted((g for g in master.signals if g.type != "Real" and g.name in recorded), key=lambda g: g.index)
    columns = ["t"] + [g.name for g in sig_r] + [g.name for g in sig_i]
    n_steps = int(round((s.stop_time - s.start_time) / s.master.step_size))
    every = 1 if s.master.output_interval is None else int(round(s.master.output_interval / s.master.step_size))
    n_rows = n_steps // every + 2
    previous, man = None, None
    if out is not None:
        previous = _set_aside_previous(out)
        man = _fresh_manifest(out)
    try:
        result, status, error = _stream(vsys, ssd_path, master, columns, sig_r, sig_i, n_rows, out, man,
                                        bar, plot, record, tree_models)
    except BaseException:  # an error of our own (a full disk, a bug): the earlier result comes back
        if previous is not None:
            _settle_previous(out, previous, "failed", None, sys.exc_info()[1])
        raise
    if previous is not None:
        _settle_previous(out, previous, status, result, error)
    if error is not None:
        raise error
    return result


def _stream(vsys, ssd_path, master, columns, sig_r, sig_i, n_rows, out, man, bar, plot, record=None,
            tree_models=None):
    """Run the master, streaming the rows into ``man``'s folder; (result, status, error).
    Whatever escapes (a full disk, a bug) first rewrites summary.json as "failed" with the
    reason: a summary never stays "running" after an exit Python sees."""
    from .record import signal_labels
    labels = signal_labels(vsys, tree_models) if man is not None else {}  # (the files' figures, readers)
    summary = _summary_head(vsys, ssd_path, master, columns, record, labels)
    try:
        return _run_and_write(vsys, summary, master, columns, sig_r, sig_i, n_rows, out, man, bar, plot)
    except BaseException as exc:
        _record_failure(man, summary, master, exc)
        raise


def _record_failure(man, summary, master, exc):
    """summary.json as "failed" (a KeyboardInterrupt: "interrupted") with ``exc`` as the reason,
    the folder's manifest complete (a failed result, replaceable by the next run).  If the disk refuses even that, the
    "running" summary is removed rather than left to say the run goes on."""
    if man is None:
        return
    # a Ctrl-C before the loop's own handler (while the FMUs are loaded) is an interruption
    interrupted = isinstance(exc, KeyboardInterrupt)
    message = str(exc) or (f"interrupted at t = {master.t:.6g} s, before the first step"
                           if interrupted else type(exc).__name__)
    summary.update(status="interrupted" if interrupted else "failed", complete=False,
                   end_time_s=master.t, error={"message": message, "time_s": master.t})
    summary.pop("heartbeat", None)
    try:
        _write_summary(man, summary)
        man.finish()
    except (OSError, HemoError):
        man.forget("summary.json")
        (man.folder / "summary.json").unlink(missing_ok=True)


def _run_and_write(vsys, summary, master, columns, sig_r, sig_i, n_rows, out, man, bar, plot):
    s = vsys.system
    beat = {"last": _time.perf_counter()}

    def heartbeat():  # summary.json tells a live run (recent heartbeat, pid alive) from a dead one
        now = _time.perf_counter()
        if now - beat["last"] >= HEARTBEAT_EVERY:
            beat["last"] = now
            summary["heartbeat"] = _time.strftime("%Y-%m-%dT%H:%M:%S%z")
            summary["end_time_s"] = master.t
            _write_summary(man, summary)

    writer = _Writer(man, columns, n_rows, len(sig_r), len(sig_i), heartbeat=heartbeat,
                     pick_real=[g.index for g in sig_r], pick_int=[g.index for g in sig_i])
    _write_summary(man, summary)
    error = None
    status = "failed"
    try:
        with INTERRUPT:
            master.instantiate()
            summary["wall_time_s"]["initialization"] = master.stats.wall_init
            master.run(writer.row, progress=bar)
        status = "complete"
    except FMUFailure as exc:
        error = exc
    except KeyboardInterrupt:
        error = CosimInterrupted(out, s.start_time + master.stats.steps * s.master.step_size)
        status = "interrupted"
    except CosimError as exc:
        error = exc
    finally:
        t_write_in_loop = writer.t_write
        logs = master.logs()
        master.free()
        writer.close()
        if bar is not None and status != "complete":
            close_progress(bar)
    data = writer.data
    _finish_summary(summary, vsys, master, data, columns, sig_r + sig_i, status, error,
                    writer.t_write, t_write_in_loop)
    summary["rows_written"] = writer.seen
    summary["in_memory_every_nth_row"] = writer.keep_every
    result = CosimResult(columns=columns, data=data, summary=summary, out_dir=out, logs=logs)
    if man is not None:
        _write_logs(man, logs)
        _write_summary(man, summary)
        if plot and data.shape[0] > 1:
            from .plots import figure_names, plot_results
            man.expect(*figure_names(result))  # declared before matplotlib writes them
            plot_results(result, out / "results.png")
        man.finish()
    return result, status, error


def _settle_previous(out, previous, status, result, error):
    """The new result is written: the earlier one's files go, unless the new run failed;
    then the earlier complete result comes back to ``out`` and the failed one is kept in
    ``out.failed`` (if that is free or an earlier failed result; else it is removed)."""
    from ..outputs import remove_ours
    if status != "failed":
        remove_ours(previous, "cosim")
        return
    failed = out.with_name(out.name + ".failed")
    kept = not failed.exists() or remove_ours(failed, "cosim")
    if kept:
        os.replace(out, failed)
    else:
        remove_ours(out, "cosim")
    os.replace(previous, out)
    if result is not None:
        result.out_dir = failed if kept else None
    note = (f"the earlier result in {out} is kept" + (f"; this run's partial results are in {failed}"
                                                     if kept else f" ({failed} is not hemo-fmu's)"))
    if error is not None and error.args:
        error.args = (f"{error.args[0]} ({note})",) + error.args[1:]


def _fresh_manifest(out: Path):
    """``out`` as a new cosim folder with its manifest (owner: this process)."""
    from ..manifest import Manifest
    out.mkdir(parents=True, exist_ok=True)
    man = Manifest(out, "cosim")
    man.save()
    return man


def _set_aside_previous(out: Path):
    """Rename an earlier result in ``out`` aside (``.out.old-<pid>``) so that the new run
    streams into a fresh folder; the old one is deleted once the new one is written, and a
    run killed before that leaves it beside ``out`` (cleaned by the next run, or put back
    if ``out`` is missing)."""
    from ..outputs import check_output_dir, clean_leftovers
    clean_leftovers(out, "cosim")
    if not out.exists() or not any(out.iterdir()):
        return None
    check_output_dir(out, "cosim")  # again, under the lock: still exactly our result
    previous = out.with_name(f".{out.name}.old-{os.getpid()}")
    os.replace(out, previous)
    return previous


# Beyond this many macro steps a co-simulation is refused up front (1e8 steps of 3 FMUs are
# over an hour at the rate below).  The rate is what one FMU's step costs the master with
# the bundled native FMUs (cosim's closing line prints the loop's wall time); a pythonfmu
# FMU costs several times more, so its estimate is low.
MAX_MACRO_STEPS = 1e8
SECONDS_PER_FMU_STEP = 1.5e-5


def check_experiment(vsys, ssd_path) -> str:
    """Refuse an experiment beyond reason (a negative start, too many steps); else its
    estimate as text."""
    from .errors import MasterSettingsError
    s = vsys.system
    where = str(ssd_path) if ssd_path is not None else s.name
    if s.start_time < 0:
        raise MasterSettingsError(where, "DefaultExperiment startTime", f"{s.start_time:g} s is negative",
                                  "start at 0 s or later")
    n_steps = (s.stop_time - s.start_time) / s.master.step_size
    seconds = n_steps * len(s.components) * SECONDS_PER_FMU_STEP
    hours = seconds / 3600
    if not math.isfinite(n_steps) or n_steps > MAX_MACRO_STEPS:
        raise MasterSettingsError(
            where, "DefaultExperiment stopTime", f"{s.stop_time:g} s at a step of {s.master.step_size:g} s "
            f"is {n_steps:.3g} macro steps, about {hours:.3g} h for {count(len(s.components), 'FMU')} (limit "
            f"{MAX_MACRO_STEPS:.0e} steps)", "lower stopTime or raise the step size")
    when = f"{seconds / 60:.3g} min" if seconds >= 60 else f"{seconds:.2g} s"
    return (f"{count(round(n_steps), 'macro step')} of {s.master.step_size:g} s, {count(len(s.components), 'FMU')}; "
            f"estimated {when}")


def _summary_head(vsys, ssd_path, master, columns, record=None, labels=None):
    from .record import parse_patterns
    s, ms = vsys.system, vsys.system.master
    labels = labels or {}
    return {
        "system": s.name,
        "ssd": str(ssd_path) if ssd_path is not None else None,
        # "running" until the last write; a "running" summary whose pid is gone (or whose
        # heartbeat is older than a few seconds) belongs to a run that was killed
        "status": "running",
        "complete": False,
        "pid": os.getpid(),
        "heartbeat": _time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "error": None,
        "start_time_s": s.start_time,
        "stop_time_s": s.stop_time,
        "end_time_s": s.start_time,
        "master": {
            "step_size_s": ms.step_size, "algorithm": ms.algorithm,
            "order": master.order if ms.algorithm == "gauss-seidel" else None,
            "extrapolation": ms.extrapolation, "iterate": ms.iterate,
            "tolerance": ms.tolerance if ms.iterate else None,
            "absolute_tolerance": ms.absolute_tolerance if ms.iterate else None,
            "max_iterations": ms.max_iterations if ms.iterate else None,
            "hold": ms.hold if ms.iterate else None,
            "output_interval_s": ms.output_interval or ms.step_size,
            "period_s": ms.period,
        },
        "components": {c.name: {"source": c.source,
                                "model": vsys.descriptions[c.name].modelName,
                                "parameters_bound": len(c.parameter_values())}
                       for c in s.components},
        "signals": columns[1:],
        # --record's patterns (None: the default set, cosim/record.py)
        "record": parse_patterns(record) if record is not None else None,
        # what the figures call the probe signals (the vessel, or the probe's name)
        "signal_labels": {c: labels[c] for c in columns[1:] if c in labels},
        "wall_time_s": {},
        "units": "SI as the FMUs declare them (Pa, m^3/s, m^3, s); mmHg where named",
    }


def _finish_summary(summary, vsys, master, data, columns, signals, status, error, t_write=0.0,
                    t_write_in_loop=0.0):
    st = master.stats
    s, ms = vsys.system, vsys.system.master
    # results.csv is flushed every second of wall time during the loop: that I/O is reported
    # separately, not as the master's per-step cost
    loop = st.wall_loop - t_write_in_loop
    summary["status"] = status
    summary["complete"] = status == "complete"
    summary["pid"] = None
    summary["steps"] = st.steps
    summary["end_time_s"] = s.start_time + st.steps * ms.step_size
    if error is not None:
        if isinstance(error, FMUFailure):
            summary["error"] = {"message": str(error), "component": error.component, "time_s": error.time,
                                "call": error.call, "fmu_log": [f"[{a}] {b}" for a, b in error.log[-50:]]}
        else:
            summary["error"] = {"message": str(error) or type(error).__name__, "time_s": master.t}
    summary["wall_time_s"].update({
        "initialization": st.wall_init,
        "loop": loop,
        "inside_fmi2DoStep": st.wall_do_step,
        "inside_fmi2Get_fmi2Set": st.wall_exchange,
        "master_own": loop - st.wall_do_step - st.wall_exchange,
        "per_component_fmi2DoStep": st.per_component,
        "writing_results": t_write,
    })
    # share of the loop outside the units' fmi2DoStep (the master's code and the exchange
    # calls), and the part of it spent in the master's own code
    summary["master_share"] = (loop - st.wall_do_step) / loop if loop > 0 else None
    summary["master_own_share"] = ((loop - st.wall_do_step - st.wall_exchange) / loop
                                   if loop > 0 else None)
    summary["iterations"] = {"passes": st.passes,
                             "mean_passes_per_step": st.passes / st.steps if st.steps else None,
                             "max_passes": st.max_passes, "unconverged_steps": st.unconverged_steps}
    if data.shape[0] > 1:
        t = data[:, 0]
        window = np.ones(len(t), dtype=bool)
        if ms.period and t[-1] - t[0] >= ms.period * (1 - 1e-9):
            # (t_end - period, t_end]: one full period, its first point left out (periodic)
            window = t > t[-1] - ms.period * (1 - 1e-9)
        stats = {}
        for k, g in enumerate(signals, start=1):
            v = data[window, k]
            entry = {"unit": g.unit, "min": float(np.min(v)), "max": float(np.max(v)), "mean": float(np.mean(v))}
            if g.unit == "Pa":
                entry.update({"min_mmHg": entry["min"] / MMHG, "max_mmHg": entry["max"] / MMHG,
                              "mean_mmHg": entry["mean"] / MMHG})
            stats[g.name] = entry
        summary["signal_statistics"] = stats
        summary["statistics_window_s"] = [float(t[window][0]), float(t[window][-1])]
    # false: a pressure far outside physiology (checks.pressure_warning), likely a unit slip
    warning = pressure_warning(_peak_pressures_mmHg(data, signals))
    summary["plausible"] = warning is None
    summary["plausibility_warning"] = warning


def _peak_pressures_mmHg(data, signals):
    """The largest |P| [mmHg] of each pressure signal (unit Pa) over every row kept."""
    if data.shape[0] == 0:
        return {}
    return {g.name: float(np.max(np.abs(data[:, k]))) / MMHG
            for k, g in enumerate(signals, start=1) if g.unit == "Pa"}


def _write_summary(man, summary):
    if man is None:
        return
    # recorded in the manifest (with results.csv's prefix: a checkpoint), then atomically written
    man.write("summary.json", json.dumps(summary, indent=2, default=_json_default).encode())


def _json_default(obj):
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return str(obj)


def _write_logs(man, logs):
    for name, lines in logs.items():
        if lines:
            man.write(f"fmu_logs/{name}.log", "".join(f"[{a}] {b}\n" for a, b in lines).encode())


def key_pressure(summary: dict):
    """(signal, its statistics) of the pressure a modeller reads first: the inlet pressure
    of the tree (the first recorded ``<component>.inlet.P``), else the highest recorded
    pressure (the arterial one); None when the run recorded no pressure in Pa."""
    stats = {name: st for name, st in (summary.get("signal_statistics") or {}).items()
             if isinstance(st, dict) and st.get("max_mmHg") is not None}
    if not stats:
        return None
    for name in summary.get("signals") or stats:
        if name in stats and name.endswith(".inlet.P") and not name.startswith(("wk_", "heart.", "venous.")):
            return name, stats[name]
    name = max(stats, key=lambda n: stats[n]["max_mmHg"])
    return name, stats[name]


def pressure_words(summary: dict) -> str:
    """``tree.inlet.P 109/69 mmHg, mean 93 mmHg (last cycle)``: the key pressure's systolic
    (max), diastolic (min) and mean over the statistics window; "" when none was recorded."""
    key = key_pressure(summary)
    if key is None:
        return ""
    name, st = key
    period = (summary.get("master") or {}).get("period_s")
    ran = (summary.get("end_time_s") or 0) - (summary.get("start_time_s") or 0)
    # the statistics are those of the last period when the run lasted one (summary.json)
    over = "last cycle" if period and ran >= period * (1 - 1e-9) else "whole run"
    return (f"{name} {st['max_mmHg']:.0f}/{st['min_mmHg']:.0f} mmHg, mean {st['mean_mmHg']:.0f} mmHg "
            f"({over})")


def print_report(result: CosimResult, stream=None):
    """The closing line of a co-simulation: what ran, how it ended, the key pressure
    (``pressure_words``), the loop's wall time and where the results are."""
    stream = stream if stream is not None else sys.stdout
    s = result.summary
    wall = s["wall_time_s"]
    state = "complete" if result.complete else f"INCOMPLETE ({s['status']})"
    share = s.get("master_share")
    own = s.get("master_own_share")
    pressure = pressure_words(s)
    print(f"{s['system']}: {count(s['steps'], 'step')} of {s['master']['step_size_s']:g} s to t = "
          f"{s['end_time_s']:.6g} s, {state}{'; ' + pressure if pressure else ''}; "
          f"loop {wall.get('loop', 0):.2f} s wall, outside "
          f"fmi2DoStep {(share or 0) * 100:.1f} % (master's own code {(own or 0) * 100:.1f} %)"
          + (f"; results in {result.out_dir}" if result.out_dir else ""), file=stream)
