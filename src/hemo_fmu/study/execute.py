"""Run a study: every sample without a result, on Dask workers, persisted as it completes.

``run_study`` is the Python API and what ``hemo-fmu study`` calls:

* no ``scheduler``: a ``distributed.LocalCluster`` of ``workers`` processes
  (default: one per usable core), one thread each, NUMBA_NUM_THREADS=1;
* ``scheduler="tcp://host:port"``: ``distributed.Client(address)`` of a
  running cluster, whose workers must have hemo_fmu installed;
* ``client=``: an existing ``distributed.Client`` (scripts, tests);
* ``workers=0``: no Dask, the samples run one after another in this process.

Each sample is one task (``run_one``): apply the values to the base, run to
periodic state, extract the features.  Failures of the sample itself are
caught in the task and become its result (status ``failed`` for a
SimulationError, ``invalid`` for values that cannot be applied, ``error`` for
anything else); the driver writes each result to DIR as soon as it arrives.
Lost tasks (cancelled, scheduler gone) are not written, so the next run of the
same command runs them; a sample that kills its worker repeatedly (Dask's
KilledWorker) is recorded as ``error``.
"""
from __future__ import annotations

import asyncio
import logging
import math
import os
import signal
import sys
import threading
import time
import uuid

from ..errors import HemoError, OutputError, ScenarioError, SimulationError
from ..progress import count
from .features import feature_columns, sample_features
from .runners import make_runner
from .sampling import make_design
from .sobol import study_sobol_indices
from .spec import ParameterError, load_study
from .storage import ResultStore

TAIL_COLUMNS = ("converged", "cycles", "cycle_difference_mmHg", "wall_time_s", "cpu_time_s", "status",
                "message")
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


class StudyRunError(HemoError):
    """The study could not be executed (cluster unreachable, workers without hemo_fmu, ...)."""


class StudyTable(list):
    """The rows of a study (dicts, id order), with what describes them.

    Attributes: ``columns`` (samples.csv order), ``n_samples`` (of the design),
    ``complete`` (every sample has a result), ``sobol`` (rows of sobol.csv for
    Saltelli designs, else None), ``out`` (the results directory).
    """

    def __init__(self, rows, columns, n_samples, out, sobol=None):
        super().__init__(rows)
        self.columns, self.n_samples, self.out, self.sobol = list(columns), n_samples, out, sobol

    @property
    def complete(self):
        """Every sample has a result (ok, failed or invalid; an error will run again)."""
        return len(self) == self.n_samples and all(r.get("status") != "error" for r in self)

    def column(self, name):
        """One column as a numpy array (float, NaN where missing, for numeric columns)."""
        import numpy as np
        values = [r.get(name) for r in self]
        if all(isinstance(v, (int, float)) or v is None for v in values):
            return np.array([math.nan if v is None else float(v) for v in values])
        return np.array(values, dtype=object)


def table_columns(study, runner, design):
    return (["id"] + (["block"] if design.blocks is not None else []) + list(study.parameter_names)
            + feature_columns(runner.probe_names, study.pwv) + list(TAIL_COLUMNS))


def run_one(runner, sample_id, values, pwv=()):
    """One sample: the task each worker runs.  Returns (row, waveforms or None); never raises
    for a failure of the sample itself."""
    t0, c0 = time.perf_counter(), time.process_time()
    row = {"id": int(sample_id), **values, "converged": None, "cycles": None,
           "cycle_difference_mmHg": None, "status": "ok", "message": ""}
    waveforms = None
    try:
        out = runner.run_sample(values)
        row.update(sample_features(out.times, out.P, out.Q, runner.probe_names, pwv, out.distance))
        diff = out.cycle_difference_mmHg
        row.update(converged=out.converged, cycles=out.cycles,
                   cycle_difference_mmHg=None if diff is None else float(diff))
        if not out.converged:
            row["message"] = (f"not periodic after {count(out.cycles, 'cycle')} (cycle difference "
                              f"{diff if diff is not None else math.nan:.3g} mmHg); raise run.max_cycles")
        waveforms = {"t": out.times, "P": out.P, "Q": out.Q, "A": out.A}
    except SimulationError as exc:
        row.update(status="failed", message=str(exc))
    except (ParameterError, ScenarioError) as exc:
        row.update(status="invalid", message=str(exc))
    except Exception as exc:  # a sample must not stop the study; the message says what happened
        row.update(status="error", message=f"{type(exc).__name__}: {exc}")
    row["wall_time_s"] = time.perf_counter() - t0
    row["cpu_time_s"] = time.process_time() - c0  # < wall time when the core is shared
    return row, waveforms


def _preflight():
    """Run on a worker before the samples: can it import the toolkit?"""
    import hemo_fmu
    return hemo_fmu.__version__


class Progress:
    """A progress bar over samples on stderr (one line per 5 % when not a terminal)."""

    def __init__(self, name, total, already, enabled=True, stream=None):
        self.name, self.total, self.done, self.already = name, total, 0, already
        self.failed = 0
        self.enabled = enabled and total > 0
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.perf_counter()
        self._last_line = -1
        if self.enabled:
            if already:
                print(f"study {name}: {count(already, 'sample')} already done, {total} to run", file=self.stream)
            self._draw()

    def update(self, status):
        self.done += 1
        if status != "ok":
            self.failed += 1
        if self.enabled:
            self._draw()

    def _draw(self):
        elapsed = time.perf_counter() - self.t0
        frac = self.done / self.total
        eta = elapsed / self.done * (self.total - self.done) if self.done else math.nan
        width = 30
        bar = "#" * int(round(frac * width)) + "-" * (width - int(round(frac * width)))
        text = (f"study {self.name}: [{bar}] {self.done}/{self.total} samples"
                f"{f', {self.failed} failed' if self.failed else ''}  {_hms(elapsed)} elapsed"
                f"{f', ETA {_hms(eta)}' if self.done and self.done < self.total else ''}")
        if self.tty:
            self.stream.write("\r" + text + " " * 4)
            if self.done == self.total:
                self.stream.write("\n")
            self.stream.flush()
        else:
            line = int(20 * frac)
            if line != self._last_line or self.done == self.total:
                self._last_line = line
                print(text, file=self.stream, flush=True)

    def close(self):
        if self.enabled and self.tty and self.done < self.total:
            self.stream.write("\n")
            self.stream.flush()


def _hms(seconds):
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def default_workers():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


class _sigint_ignored:
    """SIGINT ignored inside the block (main thread only), then the previous handler again."""

    def __enter__(self):
        self.saved = None
        if threading.current_thread() is threading.main_thread():
            self.saved = signal.signal(signal.SIGINT, signal.SIG_IGN)

    def __exit__(self, *exc):
        if self.saved is not None:
            signal.signal(signal.SIGINT, self.saved)
        return False


def usable_workers(workers):
    """``workers`` (default: one per usable core), capped at the usable cores with one line
    saying so: more processes than cores only share them and each costs its memory
    (``--workers 100000`` would start 100,000 processes)."""
    cores = default_workers()
    n = workers or cores
    if n > cores:
        print(f"hemo-fmu: note: --workers {n} is more than the {count(cores, 'usable core')}; starting "
              f"{count(cores, 'worker')}", file=sys.stderr)
        n = cores
    return n


def open_client(workers=None, scheduler=None, security=None, say=None):
    """(client, cluster): a LocalCluster of ``workers`` processes, or a client of ``scheduler``
    (checked by scheduler.probe_scheduler first, so that a wrong server ends in one line).
    ``say(line)`` is told what starts before it starts (a cluster takes seconds)."""
    say = say or (lambda line: None)
    if scheduler:
        say(f"connecting to the Dask scheduler at {scheduler}")
    else:  # (importing distributed alone takes a second or two: said before it)
        n = usable_workers(workers)
        say(f"starting a local Dask cluster of {count(n, 'worker process', 'worker processes')}")
    from distributed import Client, LocalCluster
    if scheduler:
        from .scheduler import connect_timeout, probe_scheduler
        probe_scheduler(scheduler, security)
        try:
            return Client(scheduler, timeout=f"{connect_timeout():g}s", security=security), None
        except (OSError, TimeoutError) as exc:
            raise StudyRunError(f"cannot reach the Dask scheduler at {scheduler} ({exc}). Fix: check "
                                "the address (tls://host:port) and that `dask scheduler` runs there, "
                                "or omit --scheduler to start a local cluster") from None
    # The worker processes ignore SIGINT (the disposition is inherited when they start): a
    # Ctrl-C in the terminal reaches the whole process group, and only this driver should
    # act on it, by cancelling the tasks and closing the cluster; workers that caught it
    # themselves would print a traceback each.  Their logging is silenced for the same
    # reason (a sample's own failure is caught in run_one and recorded, not logged).
    with _sigint_ignored():
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               env=dict(WORKER_ENV), silence_logs=logging.CRITICAL + 10)
    try:
        return Client(cluster), cluster
    except BaseException:
        cluster.close()
        raise


def _check_workers(client, timeout=60):
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError) as exc:
        raise StudyRunError(f"the Dask scheduler {client.scheduler.address} has no workers after "
                            f"{timeout} s ({type(exc).__name__}). Fix: start workers with "
                            f"`dask worker {client.scheduler.address}`") from None
    try:
        client.submit(_preflight, pure=False).result(timeout=120)
    except Exception as exc:
        raise StudyRunError(f"the Dask workers cannot run hemo_fmu ({type(exc).__name__}: {exc}). "
                            "Fix: install hemo-fmu (same version) in the workers' environment") from None


def _execute_dask(client, runner, design, todo, store, pwv, progress):
    """Submit one task per sample, persist each result as it arrives; returns lost ids."""
    from distributed import as_completed
    try:
        from distributed import KilledWorker
    except ImportError:  # pragma: no cover
        from distributed.scheduler import KilledWorker
    _check_workers(client)
    token = uuid.uuid4().hex[:10]
    runner_future = client.scatter(runner, broadcast=True, hash=False)
    futures = {}
    for k in todo:
        f = client.submit(run_one, runner_future, k, design.sample(k), pwv,
                          key=f"hemo-study-{token}-{k}", pure=False)
        futures[f.key] = (k, f)
    lost = []
    try:
        for f in as_completed([f for _, f in futures.values()]):
            k = futures[f.key][0]
            try:
                row, waveforms = f.result()
            except KilledWorker as exc:
                row, waveforms = ({"id": k, **design.sample(k), "status": "error",
                                   "message": f"the sample killed its worker repeatedly ({exc})"}, None)
            except (Exception, asyncio.CancelledError):  # cancelled, scheduler lost: for the next run
                lost.append(k)
                continue
            _record(store, design, k, row, waveforms, progress)
            f.release()
    except BaseException:
        client.cancel([f for _, f in futures.values()], force=True)
        raise
    return lost


def _execute_local(runner, design, todo, store, pwv, progress):
    for k in todo:
        row, waveforms = run_one(runner, k, design.sample(k), pwv)
        _record(store, design, k, row, waveforms, progress)
    return []


def _record(store, design, k, row, waveforms, progress):
    if design.blocks is not None:
        row["block"] = design.blocks[k]
    store.save(k, row, waveforms)
    progress.update(row["status"])


def run_study(path, out, workers=None, scheduler=None, plot=False, progress=True, client=None,
              max_samples=None, tls=None, insecure=False) -> StudyTable:
    """Run (or resume) the study of a study file; results in ``out``; returns the table.

    workers: LocalCluster size (default and at most: the usable cores; 0 = no Dask, in this
    process); scheduler: address of a running Dask scheduler, which must be trusted (see
    scheduler.py): tls://host:port with ``tls`` = {"tls_ca_file", "tls_cert", "tls_key"}
    (PEM paths), or tcp:// on the loopback interface, or anywhere with ``insecure``;
    client: an existing Client;
    plot: write the PNGs; progress: a progress bar on stderr;
    max_samples: run at most this many of the missing samples, then stop (resumable).
    """
    if workers is not None and scheduler is not None:
        raise StudyRunError("give workers or scheduler, not both. Fix: --workers N starts a local "
                            "cluster, --scheduler ADDRESS uses a running one")
    from ..outputs import check_output_dir, output_lock
    security = None
    if scheduler is not None:  # the address and its security first: nothing else is asked
        from .scheduler import probe_scheduler, security_for
        security = security_for(scheduler, insecure=insecure, **(tls or {}))
        probe_scheduler(scheduler, security)
    from ..lock import refuse_if_held
    try:
        check_output_dir(out, "study")
    except OutputError:  # another writer's folder, half written: name the writer
        refuse_if_held(out)
        raise
    study = load_study(path)
    runner = make_runner(study)
    design = make_design(study)
    columns = table_columns(study, runner, design)
    # one writer per output (the lock all commands share), then the folder checked again
    with output_lock(out, "hemo-fmu study"):
        check_output_dir(out, "study")
        store = ResultStore(out, kind="study")
        store.lock(study.source)
        try:
            return _run(study, runner, design, columns, store, out, workers, scheduler, plot, progress,
                        client, max_samples, security)
        finally:
            store.unlock()


def _run(study, runner, design, columns, store, out, workers, scheduler, plot, progress, client,
         max_samples, security=None):
    design = store.open(study, design, runner, columns)
    columns = store.columns
    done = store.done()
    todo = [k for k in range(design.n_samples) if k not in done]
    if max_samples is not None:
        todo = todo[:max(0, int(max_samples))]
    already = len(done & set(range(design.n_samples)))
    local = workers == 0 and client is None and scheduler is None
    lost, own, bar = [], None, None
    try:
        if todo and not local and client is None:
            say = (lambda line: print(f"study {study.name}: {line}", file=sys.stderr, flush=True)) \
                if progress else None
            client, cluster = open_client(workers, scheduler, security, say=say)
            own = (client, cluster)
        bar = Progress(study.name, len(todo), already, enabled=progress)
        if todo and local:
            lost = _execute_local(runner, design, todo, store, study.pwv, bar)
        elif todo:
            lost = _execute_dask(client, runner, design, todo, store, study.pwv, bar)
    finally:
        if bar is not None:
            bar.close()
        if own is not None:
            own[0].close()
            if own[1] is not None:
                own[1].close()
        table = finish(store, study, design, runner, columns, plot=plot)
    if lost and progress:
        print(f"study {study.name}: {count(len(lost), 'sample')} {'was' if len(lost) == 1 else 'were'} lost "
              "with their workers or the scheduler; run the same command again to run them", file=sys.stderr)
    n_err = sum(1 for r in table if r["status"] == "error")
    if n_err and progress:
        print(f"study {study.name}: {count(n_err, 'sample')} ended in an unexpected error (status error, see "
              f"message in samples.csv); {'it runs' if n_err == 1 else 'they run'} again on the next run",
              file=sys.stderr)
    if progress:
        n_bad = sum(1 for r in table if r["status"] != "ok")
        print(f"study {study.name}: {len(table)}/{design.n_samples} samples in {out}"
              f"{f' ({n_bad} not ok, see status/message in samples.csv)' if n_bad else ''}"
              f"{'' if table.complete else '; run the same command again to finish'}", file=sys.stderr)
    return table


def finish(store, study, design, runner, columns, plot=False) -> StudyTable:
    """Rebuild samples.csv, waveforms.npz (and sobol.csv, PNGs) from the per-sample files."""
    rows, waves = store.collect(design)
    rows = [{c: r.get(c) for c in columns} for r in rows]  # every row has every column
    store.write_csv(rows, columns)
    store.write_waveforms(rows, waves, runner.probe_names)
    sobol = None
    features = feature_columns(runner.probe_names, study.pwv)
    if design.blocks is not None:
        sobol = study_sobol_indices(rows, design, features)
        store.write_csv(sobol, ["feature", "parameter", "S1", "S1_conf", "ST", "ST_conf", "rows_used"],
                        name="sobol.csv")
    table = StudyTable(rows, columns, design.n_samples, store.out, sobol)
    if plot:
        from .plots import plot_study, png_names
        store.expect(png_names(table, runner.probe_names, study))
        plot_study(store.out, table, runner.probe_names, study)
    return table
