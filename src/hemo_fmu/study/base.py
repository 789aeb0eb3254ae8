"""What a study runs: the ``Runner`` interface and the ``SampleOutput`` of one sample.

``runners.ScenarioRunner`` (network scenarios) and ``ssp_runner.SSPRunner`` (SSP
systems) implement it; ``runners.make_runner`` picks one for a study's base.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


@dataclass
class SampleOutput:
    """The last cycle of one sample at every probe (SI units)."""
    times: np.ndarray  # (n + 1,) s from the start of the last cycle; the last point closes it
    P: np.ndarray  # (n + 1, n_probes) Pa
    Q: np.ndarray  # m^3/s
    A: np.ndarray  # m^2
    converged: bool
    cycles: int
    cycle_difference_mmHg: float | None
    distance: object = None  # callable (probe a, probe b) -> path length [m], or None


class Runner(ABC):
    kind = "abstract"
    probe_names: list

    @abstractmethod
    def run_sample(self, values: dict) -> SampleOutput:
        """Run one sample; values maps parameter names to their values."""

    def describe(self) -> dict:
        return {"kind": self.kind, "probes": list(self.probe_names)}

    def identity(self) -> bytes:
        """Bytes of the base's data beyond its main file (part of the results' fingerprint)."""
        return b""
