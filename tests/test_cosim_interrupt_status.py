"""A Ctrl-C that reaches cosim before its loop's own handler (while the FMUs are being loaded
and initialised) leaves a summary that says "interrupted", not "failed" or "running"."""
from __future__ import annotations

import json

import pytest

import hemo_fmu.cosim.run as cosim_run


def test_an_interrupt_before_the_first_step_is_recorded_as_such(ibif, tmp_path, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cosim_run, "_run_and_write", interrupted)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        cosim_run.run_cosim(ibif, out, progress=False)
    summary = json.loads((out / "summary.json").read_text())  # no earlier result to restore
    assert summary["status"] == "interrupted" and summary["complete"] is False
    assert "before the first step" in summary["error"]["message"]
