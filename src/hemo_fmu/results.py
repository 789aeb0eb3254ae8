"""Write a run's results: probes.csv, summary.json (and the PNGs through plots.py).

Everything is written into a sibling temporary directory that replaces DIR
only once complete (an atomic swap, see hemo_fmu.outputs), so a failed or killed
run never leaves a half-written DIR that looks like a result, and the previous
result survives until the new one is in place.
"""
from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from .checks import pressure_warning
from .manifest import write_error
from .outputs import check_output_dir, clean_leftovers, new_partial, output_lock, remove_ours, swap_in, writing
from .units import MMHG
from .controller import QUANTITIES as SAMPLE_QUANTITIES, RunResult

QUANTITIES = ("P", "Q", "A", "u")  # Pa, m^3/s, m^2, m/s
P_ELASTIC = SAMPLE_QUANTITIES.index("P_elastic")


def viscous_probes(model) -> set:
    """The probes on a viscoelastic wall: their P includes the wall's viscous part, and
    probes.csv gives the elastic part beside it."""
    return {p.name for p in model.probes if model.vessel(p.vessel).is_viscoelastic()}


def probe_table(result: RunResult, quantities=QUANTITIES, viscous=()):
    """Header and rows of probes.csv: t [s], then <probe>:P, :Q, :A, :u for each probe
    (only the ``quantities`` asked for, in that order: openBF's write_results), and
    <probe>:P_elastic after them for the probes named in ``viscous`` when P is asked for."""
    cols = [QUANTITIES.index(q) for q in QUANTITIES if q in quantities]
    header, columns = ["t"], [result.times]
    for k, name in enumerate(result.probe_names):
        mine = cols + ([P_ELASTIC] if name in viscous and "P" in quantities else [])
        header += [f"{name}:{SAMPLE_QUANTITIES[m]}" for m in mine]
        columns += [result.samples[:, k, m] for m in mine]
    return header, np.column_stack(columns)


def peak_pressures_mmHg(result: RunResult) -> dict:
    """The largest |P| [mmHg] recorded at each probe (every sample written)."""
    return {name: float(np.max(np.abs(result.samples[:, k, 0]))) / MMHG
            for k, name in enumerate(result.probe_names)} if len(result.times) else {}


def summary(result: RunResult, model, scenario_path) -> dict:
    """The run in numbers: what ran, how long, and per-probe pressures and flows over the window."""
    probes = {}
    for k, name in enumerate(result.probe_names):
        P = result.samples[:-1, k, 0] if result.periodic else result.samples[:, k, 0]
        Q = result.samples[:-1, k, 1] if result.periodic else result.samples[:, k, 1]
        probes[name] = {
            "systolic_P_Pa": float(P.max()), "diastolic_P_Pa": float(P.min()),
            "mean_P_Pa": float(P.mean()), "systolic_P_mmHg": float(P.max() / MMHG),
            "diastolic_P_mmHg": float(P.min() / MMHG), "mean_P_mmHg": float(P.mean() / MMHG),
            "mean_Q_m3_per_s": float(Q.mean()), "peak_Q_m3_per_s": float(Q.max()),
        }
    warning = pressure_warning(peak_pressures_mmHg(result))
    return {
        "scenario": str(scenario_path),
        "name": model.name,
        "mode": "periodic" if result.periodic else "transient",
        "cycles_run": result.cycles,
        "converged": bool(result.converged),
        # "interrupted": Ctrl-C or SIGTERM stopped the run; the files hold what was complete
        "status": "interrupted" if getattr(result, "interrupted", False) else "complete",
        "complete": not getattr(result, "interrupted", False),
        "cycle_difference_mmHg": result.cycle_difference_mmHg,
        "tolerance_mmHg": model.run.tolerance_mmHg if result.periodic else None,
        "wall_time_s": result.wall_time,
        "cells": result.n_cells,
        "time_steps": result.steps,
        "time_steps_last_window": result.steps_last_window,
        "dt_mean_s": result.window / max(1, result.steps_last_window),
        "cfl": model.run.cfl,
        "window_s": [float(result.times[0]), float(result.times[-1])],
        "probes": probes,
        # false: a pressure far outside physiology (checks.pressure_warning), likely a unit slip
        "plausible": warning is None,
        "plausibility_warning": warning,
        "units": "SI: t s, P Pa, Q m^3/s, A m^2, u m/s (mmHg where named)",
        # on a viscoelastic wall P is the total pressure: the elastic P(A) and the wall's
        # viscous part; probes.csv has the elastic part as <probe>:P_elastic
        "pressure": "total (elastic + the wall's viscous part where Gamma > 0)",
    }


class PlotsInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM came while the PNGs were drawn: the run's files are in ``out_dir``
    (swapped in, complete), the figures in ``left_out`` are not (none half-written)."""

    def __init__(self, out_dir, left_out):
        super().__init__(f"interrupted while drawing {', '.join(left_out)}")
        self.out_dir, self.left_out = out_dir, left_out


def write_results(result: RunResult, model, scenario_path, out_dir, plot=False, title=None) -> Path:
    """Write the result into ``out_dir`` (refused, touching nothing, unless hemo-fmu may write
    there: outputs.check_output_dir; the CLI checks before the run, this checks again).
    Holds the output's lock while it writes (the CLI holds it for the whole command).
    A write the disk refuses is a WriteError and the earlier result stays; a Ctrl-C while
    the figures are drawn keeps the run without them (PlotsInterrupted, after the swap)."""
    target = out_dir
    with writing(target, "hemo-fmu run", lambda: check_output_dir(target, "run")) as out_dir:
        try:
            left_out = _write_swapped(result, model, scenario_path, out_dir, plot, title)
        except OSError as exc:  # a staging folder or a rename the disk refused: one line
            raise write_error(out_dir, exc, "the earlier result, if any, is unchanged") from None
    if left_out:
        raise PlotsInterrupted(out_dir, left_out)
    return out_dir


def _write_swapped(result, model, scenario_path, out_dir, plot, title):
    with output_lock(out_dir, "hemo-fmu run"):
        clean_leftovers(out_dir, "run")
        new = new_partial(out_dir, "run")
        try:
            left_out = _write_files(new, result, model, scenario_path, plot, title)
            new.finish()
            swap_in(new, out_dir)
        except BaseException:  # a failed or interrupted write leaves no half-written folder
            if new.folder != out_dir:  # (not swapped in yet)
                remove_ours(new.folder, "run")
            raise
    return left_out


def _write_files(new, result, model, scenario_path, plot, title):
    """probes.csv, summary.json and (``plot``) the PNGs into ``new``; the PNGs left out."""
    header, table = probe_table(result, model.write_results or QUANTITIES, viscous_probes(model))
    text = io.StringIO()
    np.savetxt(text, table, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
    new.write("probes.csv", text.getvalue().encode())
    new.write("summary.json", json.dumps(summary(result, model, scenario_path), indent=2).encode())
    return _write_plots(new, result, model, title) if plot else []


def _write_plots(new, result, model, title):
    """The PNGs, one by one; a Ctrl-C (SIGTERM) stops drawing and returns the ones not
    finished: the converged run is worth more than its figures, which a rerun can draw.
    probes.png (and probes_2.png ... when a network's probes fill more than a page),
    space_time.png, and network.png for a network of more than one vessel."""
    from . import plots
    labels = plots.probe_labels(model)
    pages, _ = plots.probe_pages(plots.probe_traces(result, labels, model.plot_probes))
    jobs = []
    for k, name in enumerate(plots.page_file_names("probes", max(1, len(pages)))):
        jobs.append((name, lambda p, k=k: plots.plot_probes(result, p, title=title, chosen=model.plot_probes,
                                                            labels=labels, page=k)))
    if result.fields:
        jobs.append(("space_time.png", lambda p: plots.plot_space_time(result.fields, p, title=title)))
    if len(model.vessels) > 1:
        jobs.append(("network.png", lambda p: plots.plot_network(model, result, p, title=title)))
    new.expect(*[name for name, _ in jobs])  # declared before matplotlib writes them
    for k, (name, draw) in enumerate(jobs):
        try:
            draw(new.folder / name)
        except KeyboardInterrupt:
            left_out = [n for n, _ in jobs[k:]]
            for n in left_out:  # (atomic_write removed its temporary: nothing half-written)
                new.forget(n)
            return left_out
    return []
