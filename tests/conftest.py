"""The session-wide FMU fixtures (tests/support/fmus.py) for every test module, and a user
cache of the session's own (no test writes into ~/.cache/hemo-fmu)."""
import os

import pytest

from support.fmus import ibif, native_fmus, python_fmus  # noqa: F401


@pytest.fixture(scope="session", autouse=True)
def _session_cache(tmp_path_factory):
    """HEMO_FMU_CACHE: a temporary folder for the whole session (subprocesses inherit it); a
    test of the cache itself points it elsewhere with monkeypatch."""
    before = os.environ.get("HEMO_FMU_CACHE")
    os.environ["HEMO_FMU_CACHE"] = str(tmp_path_factory.mktemp("hemo_fmu_cache"))
    yield
    if before is None:
        os.environ.pop("HEMO_FMU_CACHE", None)
    else:
        os.environ["HEMO_FMU_CACHE"] = before
