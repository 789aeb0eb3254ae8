"""numba's cache of an FMU's private code copy: a stable folder keyed by content, shared by every
extraction of the same code, and a fallback (not a failure) when that folder cannot be written."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path
import pytest


@pytest.fixture(autouse=True)
def _numba_core(monkeypatch):
    """These tests guard the numba kernel, the reference the C core replaced (subprocesses
    inherit the setting)."""
    monkeypatch.setenv("HEMO_FMU_CORE", "numba")


NAME = "_hemo_fmu_cachetest01"

_INIT = "from hemo_fmu.numba_cache import cache_privately\ncache_privately(__name__, __path__[0])\n"
_MOD = textwrap.dedent("""
    import numba

    @numba.njit(cache=True)
    def twice_plus_one(x):
        return 2.0 * x + 1.0
""")
_RUN = textwrap.dedent(f"""
    import sys
    sys.path.insert(0, sys.argv[1])
    from {NAME}.mod import twice_plus_one
    assert twice_plus_one(3.0) == 7.0
    print(sum(twice_plus_one.stats.cache_hits.values()))
""")


def _copy(folder: Path) -> Path:
    pkg = folder / NAME
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(_INIT)
    (pkg / "mod.py").write_text(_MOD)
    return folder


def _run(folder, cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-c", _RUN, str(folder)], capture_output=True, text=True,
                         env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    return int(out.stdout.split()[-1])


def test_two_extractions_share_one_cache_keyed_by_the_copy(tmp_path):
    cache = tmp_path / "cache"
    first, second = _copy(tmp_path / "extract_1"), _copy(tmp_path / "extract_2")
    assert _run(first, cache) == 0  # compiled and written
    stored = list((cache / "hemo_fmu" / NAME).glob("mod.twice_plus_one-*.nbi"))
    assert len(stored) == 1
    assert not list((first / NAME / "__pycache__").glob("*.nbi"))  # nothing next to the source
    assert _run(second, cache) == 1  # another folder, same code: loaded from the cache


def test_unwritable_cache_folder_falls_back_to_numba_own_locations(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    folder = _copy(tmp_path / "extract")
    assert _run(folder, blocker / "cache") == 0  # still runs (and compiles)
    assert list((folder / NAME / "__pycache__").glob("mod.twice_plus_one-*.nbi"))  # numba's in-tree cache
