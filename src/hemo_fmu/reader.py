"""The typed reader of hemo-fmu's input files (TOML scenarios and studies, openBF YAML).

* ``Reader``: typed access to one table (numbers with their unit and sign, strings from
  a set of choices, booleans), every unknown key refused; a problem is an error naming
  the file, the field and the fix ("where: what. Fix: how");
* ``read_toml``: the tables of a TOML file, or a named error (missing, not UTF-8, bad
  syntax); ``table_array``: a ``[[key]]`` array of tables, or a named error;
* ``check_name``: a name that can safely become a file name, a CSV header or part of the
  "vessel:end" syntax; ``check_unique``: names used once.

The errors are ``hemo_fmu.errors.ScenarioError`` (or the ``error`` class a reader is
given, e.g. the study's StudyError, a subclass of it).
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

from .errors import ScenarioError


class Reader:
    """Typed access to one table (a TOML table, a YAML mapping) of the file ``source``, at
    ``path`` (e.g. "vessels[2]"), with only the keys ``allowed``: every problem is an
    ``error`` (default ScenarioError) that names the file, the field and the fix."""

    def __init__(self, source, table, path, allowed, error=ScenarioError):
        self.source, self.table, self.path, self.error = source, table, path, error
        if not isinstance(table, dict):
            raise error(source, path, f"{table!r} is not a table", f"write [{path}] as a TOML table")
        unknown = set(table) - allowed
        if unknown:
            key = sorted(unknown)[0]
            self.fail(key, "unknown key", f"remove it or use one of: {', '.join(sorted(allowed))}")

    def fail(self, key, problem, fix):
        field = f"{self.path}.{key}" if self.path else key
        raise self.error(self.source, field, problem, fix)

    def has(self, key):
        return key in self.table

    def number(self, key, default=None, positive=False, nonnegative=False, unit=""):
        if key not in self.table:
            if default is None:
                self.fail(key, "missing", f"give {key} as a number in {unit or 'SI units'}")
            return default
        value = self.table[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.fail(key, f"{value!r} is not a finite number", f"give {key} as a number in {unit or 'SI units'}")
        if positive and value <= 0:
            self.fail(key, f"{value} must be > 0", f"give a positive {key} in {unit or 'SI units'}")
        if nonnegative and value < 0:
            self.fail(key, f"{value} must be >= 0", f"give a non-negative {key} in {unit or 'SI units'}")
        return float(value)

    def string(self, key, default=None, choices=None):
        if key not in self.table:
            if default is None:
                self.fail(key, "missing", f"give {key} as a string" +
                          (f" (one of {', '.join(choices)})" if choices else ""))
            return default
        value = self.table[key]
        if not isinstance(value, str):
            self.fail(key, f"{value!r} is not a string", f"write {key} as a quoted string")
        if choices and value not in choices:
            self.fail(key, f"{value!r} is not known", f"use one of: {', '.join(choices)}")
        return value

    def boolean(self, key, default):
        value = self.table.get(key, default)
        if not isinstance(value, bool):
            self.fail(key, f"{value!r} is not true/false", f"write {key} = true or false")
        return value


def read_toml(path, what="scenario", error=ScenarioError) -> dict:
    """The tables of a TOML file, or a named error for a missing file or bad syntax."""
    from .filetypes import check_input_file
    path = Path(path)
    if not path.exists():
        raise error(str(path), "file", "does not exist", f"give the path of a {what} .toml file")
    check_input_file(path, f"a {what} .toml file", error)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise error(str(path), "file", f"is not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset "
                    f"{exc.start})", "save the file as UTF-8 (TOML files are UTF-8)") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(str(path), "file", f"is not valid TOML ({exc})", "fix the TOML syntax") from None
    except RecursionError:  # tomllib recurses once per nested array or inline table
        raise error(str(path), "file", "is nested too deeply to read",
                    "flatten its nested arrays or tables") from None


def table_array(top, data, key):
    """``data[key]`` as a list of tables ([[key]]), or a named error (``ports = 5``)."""
    value = data.get(key, [])
    if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
        top.fail(key, f"{value!r} is not an array of tables", f"write each entry as a [[{key}]] table")
    return value


# Names reach file paths (the scenario name), CSV headers ("<probe>:P") and the "vessel:end"
# syntax, so they are restricted: no control characters (a newline), no quotes, commas,
# slashes or backslashes, no blanks at either end; vessel and probe names take no ":" either.
_UNSAFE_NAME_CHARS = set(',"\'/\\') | {chr(c) for c in range(32)} | {chr(127)}


def check_name(source, field, name, colon=True):
    """Raise a named ScenarioError when ``name`` cannot safely be a name (see above)."""
    bad = sorted({c for c in name if c in _UNSAFE_NAME_CHARS or (not colon and c == ":")})
    if not name.strip() or name != name.strip() or bad or name in (".", ".."):
        what = "is empty" if not name.strip() else (
            f"contains {', '.join(repr(c) for c in bad)}" if bad else "is not a usable name")
        extra = "" if colon else " or colons"
        raise ScenarioError(source, field, f"{name!r} {what}",
                            f"use letters, digits, spaces, '-', '_', '.' (no commas, quotes, slashes{extra})")


def check_unique(source, what, names):
    """Raise a named ScenarioError at the second use of a name in ``names`` (``what[k].name``)."""
    seen = set()
    for k, n in enumerate(names):
        if n in seen:
            raise ScenarioError(source, f"{what}[{k}].name", f"{n!r} is used twice", "give each a unique name")
        seen.add(n)
