"""The Python half of the FMU binary: what is easier to say in Python than in C.

The library compiles this source once per loaded copy into a private namespace (it is
not importable) and calls these functions with the GIL held.  They use only the
standard library and pythonfmu's slave API (Fmi2Slave, its log queue of LogMsg).
"""
import importlib
import os
import site
import sys
import traceback


def prepare(sites, executable, version, embedded):
    """In an interpreter an FMU started: the build's site-packages (with their .pth
    files) on sys.path.  The FMU's resources never stay on sys.path (slave_class)."""
    if embedded:
        sys._fmi2_python_embedded = True  # any later FMU copy sees it was not a Python host
    same_python = version == "%d.%d" % sys.version_info[:2]
    if getattr(sys, "_fmi2_python_embedded", False) and same_python:
        for folder in sites:
            if os.path.isdir(folder) and folder not in sys.path:
                site.addsitedir(folder)
        if executable and os.path.isfile(executable):
            sys.executable = executable  # the host program is not a Python (multiprocessing)
    started = "started by an FMU" if getattr(sys, "_fmi2_python_embedded", False) else "of the host"
    return f"Python {sys.version.split()[0]} at {sys.prefix} ({started}); sys.path: {os.pathsep.join(sys.path)}"


def _import_from(folder, name):
    """Module `name`, found in `folder` if nowhere else, with sys.path as it was after.

    The folder is first on sys.path for this import only (a module already imported, the
    host's pythonfmu say, is taken from sys.modules), and once the call returns no later
    import of the host finds the FMU's files.  What the FMU's modules import later comes
    through their packages' __path__ or sys.modules, not sys.path."""
    added = folder not in sys.path
    if added:
        sys.path.insert(0, folder)
        importlib.invalidate_caches()
    try:
        return importlib.import_module(name)
    finally:
        if added:
            while folder in sys.path:
                sys.path.remove(folder)
            sys.path_importer_cache.pop(folder, None)


def slave_class(module_name, resources):
    """The Fmi2Slave subclass the FMU's slave module defines (the most derived one)."""
    Fmi2Slave = _import_from(resources, "pythonfmu").Fmi2Slave
    module = _import_from(resources, module_name)
    found = [c for c in vars(module).values()
             if isinstance(c, type) and issubclass(c, Fmi2Slave) and c is not Fmi2Slave]
    own = [c for c in found if c.__module__ == module.__name__]
    if not (own or found):
        raise LookupError(f"{module.__file__}: defines no subclass of pythonfmu.Fmi2Slave. "
                          f"Fix: rebuild the FMU from a script that defines one")
    return max(own or found, key=lambda c: len(c.__mro__))


def new_slave(cls, instance_name, resources, visible):
    """An instance of the slave class and its log queue (pythonfmu's LogMsg list)."""
    slave = cls(instance_name=instance_name, resources=resources, visible=bool(visible))
    queue = slave._get_log_queue() if hasattr(slave, "_get_log_queue") else slave.log_queue
    return slave, queue


def drain(queue):
    """The queued messages as (status, category, text), emptying the queue."""
    items = [(int(getattr(m, "status", 0)), str(getattr(m, "category", None) or ""),
              str(getattr(m, "msg", m))) for m in queue]
    del queue[:]
    return items


def describe(exc):
    """(kind, text) of an exception raised by a slave: kind 0 is an error of this
    instance, 1 a broken interpreter (fatal), 2 an interrupt the host must see."""
    kind = 2 if isinstance(exc, KeyboardInterrupt) else 1 if isinstance(exc, (MemoryError, SystemError)) else 0
    text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
    frames = traceback.extract_tb(exc.__traceback__)
    if frames:
        last = frames[-1]
        text += f" (at {os.path.basename(last.filename)}:{last.lineno} in {last.name})"
    if isinstance(exc, ModuleNotFoundError):
        text += module_fix((exc.name or "").split(".")[0])
    return kind, text


# standard-library modules of newer Pythons than the oldest this binary runs in: no pip
# installs them
_NEWER_STDLIB = {"tomllib": (3, 11), "zoneinfo": (3, 9), "graphlib": (3, 9)}


def module_fix(package, version=None):
    """The '. Fix: ...' for a module the slave could not import (version: this Python's)."""
    version = tuple((version or sys.version_info)[:2])
    here = "%d.%d" % version
    if package in _NEWER_STDLIB and version < _NEWER_STDLIB[package]:
        needs = "%d.%d" % _NEWER_STDLIB[package]
        return (f"; it is in the standard library of Python {needs} or newer, and this Python is "
                f"{here} ({sys.prefix}). Fix: host the FMU with Python {needs}+")
    if package in getattr(sys, "stdlib_module_names", ()):
        return (f"; it is in Python's standard library, which this Python {here} does not find at "
                f"{sys.prefix}. Fix: set PYTHONHOME to the installation of the libpython loaded")
    return (f". Fix: install it into the Python this FMU runs in: "
            f"{sys.executable or 'python3'} -m pip install {package}".rstrip())
