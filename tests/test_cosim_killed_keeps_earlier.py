"""A cosim killed (SIGKILL: nothing of Python runs) while it streams a new result into a
folder that held a complete earlier one: the next command that writes there puts the earlier
result back and keeps the killed run's partial one as ``<out>.failed`` (issue 26: a killed
cosim must not replace an earlier complete result)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

from hemo_fmu.outputs import clean_leftovers

HEMO = [sys.executable, "-m", "hemo_fmu"]


def test_a_killed_cosim_gives_the_earlier_result_back(tmp_path):
    out = tmp_path / "res"
    first = subprocess.run(HEMO + ["cosim", "heart_aortic_bifurcation", "--out", str(out), "--quiet"],
                           capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert first.returncode == 0, first.stderr
    before = (out / "results.csv").read_bytes()
    second = subprocess.Popen(HEMO + ["cosim", "heart_circle_of_willis", "--out", str(out), "--quiet"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
    try:
        # kill it once the earlier result is set aside and the new one is streaming
        for _ in range(6000):  # a bound on the polls, not a time the test asserts
            aside = list(tmp_path.glob(".res.old-*"))
            if aside and (out / "results.csv").is_file() and (out / "results.csv").stat().st_size:
                break
            if second.poll() is not None:
                break
            time.sleep(0.005)
        assert second.poll() is None, "the second run ended before it could be killed"
        os.kill(second.pid, signal.SIGKILL)
    finally:
        second.wait()
    assert json.loads((out / "summary.json").read_text())["status"] == "running"
    lines = clean_leftovers(out, "cosim")
    assert any("restored the previous result" in line for line in lines), lines
    assert (out / "results.csv").read_bytes() == before
    failed = tmp_path / "res.failed"
    assert json.loads((failed / "summary.json").read_text())["system"] == "heart_circle_of_willis"
    assert not list(tmp_path.glob(".res.old-*"))
