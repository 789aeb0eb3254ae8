"""Waveforms of the scenario files: Q(t) or P(t) at a port, as tables, pulses or constants.

* ``load_waveform``: a ``waveform = {...}`` spec of a TOML scenario into a ``Waveform``
  (a file table of one period, the review's half-sine pulse, or a constant; each scaled);
* ``read_waveform_table``: a two-column file t [s], value [SI], checked (named errors);
* ``openbf_lookup_table``: the sorted table that reproduces openBF's lookup of a
  digitised table whose times step back (openBF's own inlet files do).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import ScenarioError
from .model import Waveform
from .reader import Reader

WAVEFORM_KEYS = {"file", "kind", "amplitude", "duration", "period", "scale", "constant", "lookup"}
WAVEFORM_KINDS = ("half_sine", "constant")  # the values of kind = ... (a table is file = ...)
# The forms of a port's waveform, as the errors that ask for one write them (every one is
# what load_waveform reads: tests/test_wording.py loads each)
WAVEFORM_FORMS = ('{ file = "inlet.dat" }', '{ kind = "half_sine", amplitude = 1e-6, duration = 0.4 }',
                  '{ constant = 5e-6 }', '{ kind = "constant", amplitude = 5e-6 }')
WAVEFORM_FIX = ("give waveform = " + ", ".join(WAVEFORM_FORMS[:-1]) + " or " + WAVEFORM_FORMS[-1]
                + " (each may take scale = ...)")


def _check_table_period(r, t, period):
    """A table holds one period: its last time is the period, or one sample short of it."""
    step = float(np.max(np.diff(t))) if len(t) > 1 else 0.0
    if period < float(t[-1]) * (1 - 1e-9) or period - float(t[-1]) > 1.5 * step + 1e-12:
        r.fail("period", f"{period:g} s does not match the table, whose times run from {t[0]:g} to "
               f"{t[-1]:g} s", f"give period = {t[-1]:g} (or leave it out), or a table of one whole period")


def load_waveform(source, spec, field, base_dir):
    """A waveform from its TOML spec: {file=...}, {kind="half_sine", ...}, {constant=...} or
    {kind="constant", amplitude=...} (WAVEFORM_FORMS)."""
    if not isinstance(spec, dict):
        raise ScenarioError(source, field, f"{spec!r} is not a table",
                            'write e.g. waveform = { file = "inlet.dat" }')
    r = Reader(source, spec, field, WAVEFORM_KEYS)
    scale = r.number("scale", default=1.0)
    if r.has("file"):
        path = (Path(base_dir) / r.string("file")).resolve()
        # lookup = "openbf": read a digitised table whose times step back as openBF does
        lookup = r.string("lookup", default="sorted", choices=("sorted", "openbf"))
        t, v = read_waveform_table(path, source, f"{field}.file", openbf_lookup=lookup == "openbf")
        period = r.number("period", default=float(t[-1]), positive=True, unit="s")
        _check_table_period(r, t, period)
        return Waveform("table", times=t, values=v, period=period, scale=scale, source=str(path))
    if not r.has("kind") and not r.has("constant"):
        r.fail("kind", "missing: the table has no file, kind or constant", WAVEFORM_FIX)
    kind = r.string("kind", default="constant", choices=WAVEFORM_KINDS)
    if kind == "constant":  # { constant = X } or { kind = "constant", amplitude = X }
        if r.has("constant") and r.has("amplitude"):
            r.fail("amplitude", "given together with constant", "give the value once: constant = 5e-6")
        key = "amplitude" if r.has("amplitude") and not r.has("constant") else "constant"
        return Waveform("constant", amplitude=r.number(key, unit="m^3/s or Pa"), scale=scale)
    if r.has("constant"):
        r.fail("constant", f"given with kind = {kind!r}", "give constant = ... without kind (or "
               'kind = "constant"), or the half-sine\'s amplitude and duration')
    return Waveform(kind, amplitude=r.number("amplitude", unit="m^3/s or Pa"),
                    duration=r.number("duration", positive=True, unit="s"),
                    period=r.number("period", default=0.0, nonnegative=True, unit="s"), scale=scale)


def read_waveform_table(path, source, field, openbf_lookup=False):
    """Two columns t [s], value [SI], one period, times increasing from 0.

    With ``openbf_lookup`` the times may step back (digitised curves): the table is
    replaced by the sorted one that gives the same values as openBF's lookup
    (``openbf_lookup_table``).
    """
    from .filetypes import check_input_file
    path = Path(path)
    if not path.exists():
        raise ScenarioError(source, field, f"waveform file {path} does not exist",
                            "give a path relative to the scenario file")
    check_input_file(path, "a waveform table (two columns t, value)", source=source, field=field)
    try:
        data = np.loadtxt(path, ndmin=2)
    except ValueError as exc:
        raise ScenarioError(source, field, f"waveform file {path} is malformed ({exc})",
                            "write two numeric columns: t [s] and the value in SI units") from None
    if data.shape[1] != 2 or data.shape[0] < 2:
        raise ScenarioError(source, field, f"waveform file {path} has shape {data.shape}",
                            "write at least two rows of two columns: t [s] and the value")
    t, v = data[:, 0], data[:, 1]
    if not np.all(np.isfinite(data)):
        raise ScenarioError(source, field, f"waveform file {path} contains NaN or inf",
                            "replace the non-finite values")
    if openbf_lookup and t[0] == 0.0 and np.all(t >= 0.0):
        t, v = openbf_lookup_table(t, v)
    if np.any(np.diff(t) <= 0) or t[0] < 0:
        raise ScenarioError(source, field, f"times in {path} are not increasing from t >= 0",
                            "sort the rows by time, one period starting at t = 0 (or, for a "
                            'digitised openBF inlet file, read it as openBF does: lookup = "openbf")')
    return t, v


def _openbf_value(t, v, x):
    """openBF's inlet lookup (src/boundary_conditions.jl ``inlet_from_data``): linear
    interpolation on the first row interval, in file order, with t[i] <= x <= t[i+1]."""
    for i in range(len(t) - 1):
        if t[i] <= x <= t[i + 1]:
            return v[i] + (x - t[i]) * (v[i + 1] - v[i]) / (t[i + 1] - t[i])
    return None


def openbf_lookup_table(t, v, eps=1e-9):
    """A sorted table whose linear interpolation equals openBF's lookup of (t, v).

    openBF's inlet files may be digitised curves whose times step back here and
    there (circle_of_willis_inlet.dat does, 4 times by up to 1.4 ms); openBF then
    uses, for each time, the first interval in file order that brackets it.  That
    is a piecewise-linear function with breakpoints at the sorted file times and,
    where two intervals overlap, small jumps; the returned table reproduces it
    exactly except within ``eps`` seconds of a jump.  A sorted table is returned
    unchanged.
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    if np.all(np.diff(t) > 0):
        return t, v
    xs = np.unique(t)
    out_t, out_v = [], []
    for k, x in enumerate(xs):
        value = _openbf_value(t, v, x)
        if value is None:  # outside every interval: not an openBF-readable table
            return t, v
        if k > 0:
            # the linear piece used on (x_{k-1}, x_k), evaluated at its right end
            mid = 0.5 * (xs[k - 1] + x)
            i = next(i for i in range(len(t) - 1) if t[i] <= mid <= t[i + 1])
            slope = (v[i + 1] - v[i]) / (t[i + 1] - t[i])
            at = v[i] + (x - t[i]) * slope
            if abs(at - value) > 1e-12 * (abs(value) + abs(at)) and x - eps > out_t[-1]:
                out_t.append(x - eps)
                out_v.append(at - eps * slope)
        out_t.append(x)
        out_v.append(value)
        if k + 1 < len(xs):
            mid = 0.5 * (x + xs[k + 1])
            i = next(i for i in range(len(t) - 1) if t[i] <= mid <= t[i + 1])
            right = v[i] + (x + eps - t[i]) * (v[i + 1] - v[i]) / (t[i + 1] - t[i])
            at = v[i] + (x - t[i]) * (v[i + 1] - v[i]) / (t[i + 1] - t[i])
            if abs(at - value) > 1e-12 * (abs(value) + abs(at)):
                out_t.append(x + eps)
                out_v.append(right)
    return np.array(out_t), np.array(out_v)
