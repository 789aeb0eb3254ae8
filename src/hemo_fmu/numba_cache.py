"""Where numba caches the compiled kernels of an FMU's private copy of this package.

An FMU carries the hemo_fmu code it was built from and imports it under a
private name (``_hemo_fmu_<hash of its files>``, see hemo_fmu.fmu.build).  numba
would cache that copy's ``cache=True`` functions next to the source, in the
folder the host extracted the FMU to: a new folder for every extraction (so a
recompile, about 25 s, every time) and possibly read-only.  For a private copy,
the cache lives instead in ``$NUMBA_CACHE_DIR/hemo_fmu/<name>`` (default: numba's
user cache folder), keyed by the content of the files: every FMU built from the
same code, in any folder and any process, shares one compiled kernel.  When that
folder is not writable the locator steps aside and numba's own chain (next to the
source, then the user-wide cache) decides; the installed package is not affected.
"""
from __future__ import annotations

import hashlib
import os


def cache_privately(package_name: str, package_dir: str) -> bool:
    """Route numba's cache of the package ``package_name`` (a private FMU copy) to a stable
    folder; returns False (and changes nothing) when numba's internals are not as expected."""
    try:
        from numba.core import caching
        from numba.misc.appdirs import AppDirs
    except ImportError:
        return False
    base = getattr(caching, "_CacheLocator", None)
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)  # 0.60+ / older
    if base is None or impl is None or not isinstance(getattr(impl, "_locator_classes", None), list):
        return False
    root = os.environ.get("NUMBA_CACHE_DIR") or AppDirs(appname="numba", appauthor=False).user_cache_dir
    package_dir = os.path.abspath(package_dir)
    cache_dir = os.path.join(root, "hemo_fmu", package_name)

    class PrivateCopyCacheLocator(base):
        """Cache of a function defined in the private copy: a stable folder, content stamps."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            rel = os.path.relpath(os.path.dirname(os.path.abspath(py_file)), package_dir)
            self._cache_path = os.path.normpath(os.path.join(cache_dir, rel))

        def get_cache_path(self):
            return self._cache_path

        def get_source_stamp(self):
            with open(self._py_file, "rb") as f:
                return hashlib.sha256(f.read()).hexdigest()

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            if not os.path.abspath(py_file).startswith(package_dir + os.sep):
                return None
            self = cls(py_func, py_file)
            try:
                self.ensure_cache_path()
            except OSError:
                return None  # not writable: numba's own locators decide
            return self

    impl._locator_classes.insert(0, PrivateCopyCacheLocator)
    return True


__all__ = ["cache_privately"]
