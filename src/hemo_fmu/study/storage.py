"""Resumable results of a study in its output directory.

Layout of DIR::

    study.json          manifest: fingerprint, design (every sample's values), columns
    samples/000012.npz  one file per finished sample: its row (JSON) and last-cycle waveforms
                        (000012.error.npz: the sample raised an unexpected error; it runs again)
    samples.csv         the table, one row per finished sample, in id order (rebuilt)
    waveforms.npz       all last-cycle waveforms, row k = row k of samples.csv (rebuilt)
    sobol.csv           Sobol' indices per feature and parameter (Saltelli designs)
    *.png               with --plot

The per-sample files are the source of truth.  Each is written to a temporary
name in the same directory and moved into place with ``os.replace`` (atomic on
POSIX), so a study killed at any instant leaves only complete files; a restart
lists them and runs only the samples without one.  There is one file per
sample id, so a sample can never appear twice.  ``samples.csv`` and
``waveforms.npz`` are rebuilt from them at the end of every run (also an
interrupted one), atomically too.

The manifest stores the design itself (the values of every sample), so a
restart uses exactly the samples of the first run even if another scipy
version would draw different points; a restart whose study file or base
scenario changed (another fingerprint) is refused.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
import time
import zipfile
from pathlib import Path

import numpy as np

from .sampling import Design
from .spec import StudyError

MANIFEST_VERSION = 1
_INT_COLUMNS = ("id", "cycles")
_BOOL_COLUMNS = ("converged",)
_STR_COLUMNS = ("block", "status", "message")


def _atomic_write(path: Path, write):
    """Write through ``write(file)`` to a temporary file, fsync it, then rename it over ``path``."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


class ResultStore:
    """The output directory of one study.  With ``kind`` (the CLI's and run_study's way) every
    file goes through the folder's manifest (hemo_fmu.manifest, one journal line per sample)."""

    def __init__(self, out, kind=None):
        self.out = Path(out)
        self.sample_dir = self.out / "samples"
        self.manifest_path = self.out / "study.json"
        self.record = None
        if kind is not None:
            from ..outputs import open_manifest
            self.record = open_manifest(self.out, kind, journal=True)
            self.record.dirs.add("samples")

    def _write(self, path: Path, data: bytes):
        if self.record is None:
            _atomic_write(path, lambda f: f.write(data))
        else:
            self.record.write(path.relative_to(self.out).as_posix(), data)

    def expect(self, names):
        if self.record is not None:
            self.record.expect(*names)

    # ------------------------------------------------------------------ manifest
    def lock(self, source):
        """Take DIR/ for this run (the caller holds the output's lock: hemo_fmu.lock), and
        remove the temporary files a run killed while writing left (the folder's check has
        shown they are ours: named after that run's pid in its manifest)."""
        self.sample_dir.mkdir(parents=True, exist_ok=True)
        for tmp in self.sample_dir.glob(".*.tmp-*"):
            tmp.unlink(missing_ok=True)

    def unlock(self):
        """The folder's manifest records every file as it is now (state complete)."""
        if self.record is not None:
            self.record.finish()

    def open(self, study, design, runner, columns) -> Design:
        """Create or check DIR; returns the design to run (the stored one on a restart)."""
        self.sample_dir.mkdir(parents=True, exist_ok=True)
        fingerprint = study.fingerprint(runner.identity())
        if self.manifest_path.is_file():
            try:
                manifest = json.loads(self.manifest_path.read_text())
            except ValueError as exc:
                raise StudyError(self.manifest_path, "file", f"is not readable JSON ({exc})",
                                 "delete the results directory (or give a new --out) to start over") from None
            if manifest.get("fingerprint") != fingerprint:
                raise StudyError(self.manifest_path, "fingerprint",
                                 f"{self.out} holds the results of another study (the study file or its "
                                 "base scenario changed since they were computed)",
                                 "give a new --out directory, or delete this one to start over")
            self.columns = manifest["columns"]
            self.discard_damaged()
            return Design.from_json(manifest["design"])
        manifest = {"version": MANIFEST_VERSION, "study": study.name, "source": str(study.source),
                    "fingerprint": fingerprint, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                    "runner": runner.describe(), "canonical": study.canonical(),
                    "columns": columns, "design": design.to_json()}
        self._write(self.manifest_path, json.dumps(manifest, indent=1).encode())
        self.columns = columns
        return design

    # ------------------------------------------------------------------ samples
    def sample_path(self, sample_id, error=False) -> Path:
        return self.sample_dir / f"{int(sample_id):06d}{'.error' if error else ''}.npz"

    def _ids(self, pattern):
        ids = set()
        for p in self.sample_dir.glob(pattern):
            try:
                ids.add(int(p.name.split(".")[0]))
            except ValueError:
                continue
        return ids

    def done(self) -> set:
        """Ids of the samples that have a result (status ok, failed or invalid)."""
        return self._ids("[0-9]*[0-9].npz")

    def errored(self) -> set:
        """Ids of the samples whose last run ended in an unexpected error (they run again)."""
        return self._ids("[0-9]*.error.npz") - self.done()

    def save(self, sample_id, row, waveforms=None):
        """Persist one sample (atomically): its table row and, when it ran, its waveforms.

        A row of status "error" (an unexpected exception, not a failure of the physics)
        goes to <id>.error.npz: it is listed in the table but the sample runs again on
        the next run, whose result then replaces it.
        """
        arrays = {"row": np.array(json.dumps(row))}
        if waveforms is not None:  # t in float64, the signals in float32 as in waveforms.npz
            arrays.update({k: np.asarray(v, dtype=float if k == "t" else np.float32)
                           for k, v in waveforms.items()})
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        data = buf.getvalue()
        error = row.get("status") == "error"
        self._write(self.sample_path(sample_id, error), data)
        if not error:
            self._remove(self.sample_path(sample_id, error=True))

    def load(self, sample_id):
        """(row, waveforms or None) of one sample; None when its file is unreadable."""
        path = self.sample_path(sample_id)
        if not path.is_file():
            path = self.sample_path(sample_id, error=True)
        try:
            with np.load(path, allow_pickle=False) as z:
                row = json.loads(str(z["row"]))
                wf = {k: z[k] for k in ("t", "P", "Q", "A") if k in z.files}
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            return None  # damaged: the caller discards it and the sample runs again
        return row, (wf or None)

    def discard_damaged(self, report=None):
        """Remove the sample files that are not whole npz archives (a disk that filled, a
        copy cut short) so that their samples run again, one line each on stderr: a damaged
        file must not make every rerun die.  Only each file's tail is read (a zip ends with
        its directory, which a truncated file lacks); a file damaged inside is found when
        it is read (``load``) and runs again on the next run."""
        report = report or (lambda line: print(f"hemo-fmu: {line}", file=sys.stderr))
        for path in sorted(self.sample_dir.glob("[0-9]*.npz")):
            if not zipfile.is_zipfile(path):
                sample = path.name.split(".")[0]
                self._remove(path)
                report(f"{path}: not a complete sample file (truncated?); sample {int(sample)} "
                       "runs again")

    def discard(self, sample_id):
        """Remove an unreadable result so that the sample runs again."""
        self._remove(self.sample_path(sample_id))
        self._remove(self.sample_path(sample_id, error=True))

    def _remove(self, path: Path):
        if self.record is not None:
            self.record.forget(path.relative_to(self.out).as_posix())
        path.unlink(missing_ok=True)

    # ------------------------------------------------------------------ tables
    def collect(self, design):
        """Rows and waveforms of all samples with a result or an error, in id order."""
        rows, waves = [], []
        for k in sorted(self.done() | self.errored()):
            if k >= design.n_samples:
                continue
            got = self.load(k)
            if got is None:
                self.discard(k)
                continue
            rows.append(got[0])
            waves.append(got[1])
        return rows, waves

    def write_csv(self, rows, columns, name="samples.csv"):
        text = io.StringIO()
        w = csv.writer(text, lineterminator="\n")
        w.writerow(columns)
        for row in rows:
            w.writerow([_format(row.get(c)) for c in columns])
        self._write(self.out / name, text.getvalue().encode())

    def write_waveforms(self, rows, waves, probe_names, name="waveforms.npz"):
        """All last cycles in one compressed npz: row k belongs to row k of samples.csv.

        Arrays: id (n,), status (n,), probes (p,), n_times (n,), t (n, m) [s after the
        cycle start], P [Pa], Q [m^3/s], A [m^2] (n, p, m) as float32; NaN where a
        sample has no waveform (failed) and past its n_times.
        """
        n, p = len(rows), len(probe_names)
        m = max([w["t"].shape[0] for w in waves if w is not None], default=0)
        t = np.full((n, m), np.nan)
        arrays = {q: np.full((n, p, m), np.nan, dtype=np.float32) for q in ("P", "Q", "A")}
        n_times = np.zeros(n, dtype=np.int64)
        for k, w in enumerate(waves):
            if w is None:
                continue
            nt = w["t"].shape[0]
            n_times[k] = nt
            t[k, :nt] = w["t"]
            for q in ("P", "Q", "A"):
                arrays[q][k, :, :nt] = w[q].T
        buf = io.BytesIO()
        np.savez_compressed(buf, id=np.array([r["id"] for r in rows], dtype=np.int64),
                            status=np.array([r["status"] for r in rows], dtype=str),
                            probes=np.array(probe_names, dtype=str), n_times=n_times, t=t, **arrays)
        self._write(self.out / name, buf.getvalue())


def _format(v):
    if v is None:
        return ""
    if isinstance(v, bool):
        return "True" if v else "False"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    return str(v)


def _parse(column, text):
    if column in _STR_COLUMNS:
        return text
    if text == "":
        return None
    if column in _INT_COLUMNS:
        return int(text)
    if column in _BOOL_COLUMNS:
        return text == "True"
    return float(text)


def read_table(path):
    """Rows of a samples.csv (or sobol.csv) as dicts with numbers parsed back (exactly)."""
    path = Path(path)
    if path.is_dir():
        path = path / "samples.csv"
    with open(path, newline="") as f:
        r = csv.reader(f)
        columns = next(r)
        rows = []
        for values in r:
            row = {}
            for c, v in zip(columns, values):
                if c in ("feature", "parameter"):
                    row[c] = v
                elif c == "rows_used":
                    row[c] = int(v)
                else:
                    row[c] = _parse(c, v)
            rows.append(row)
    return rows


def read_waveforms(out):
    """The arrays of DIR/waveforms.npz as a dict."""
    with np.load(Path(out) / "waveforms.npz", allow_pickle=False) as z:
        return {k: z[k] for k in z.files}
