"""The --plot PNGs of a study: feature histograms per probe, Sobol' S1/ST bars per probe."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from .features import PROBE_FEATURES

_LABELS = {"P_sys_mmHg": "systolic P [mmHg]", "P_dia_mmHg": "diastolic P [mmHg]",
           "P_mean_mmHg": "mean P [mmHg]", "PP_mmHg": "pulse pressure [mmHg]",
           "Q_mean_ml_s": "mean Q [mL/s]", "Q_peak_ml_s": "peak Q [mL/s]", "t_foot_s": "foot time [s]"}


def _safe(name):
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name)


def _grid(n):
    cols = min(4, n)
    return int(math.ceil(n / cols)), cols


def _figure(n, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows, cols = _grid(n)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.8 * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    fig.suptitle(title)
    return plt, fig, list(axes.flat[:n])


def _groups(probe_names, study):
    groups = [(p, [f"{p}.{f}" for f in PROBE_FEATURES], [_LABELS[f] for f in PROBE_FEATURES])
              for p in probe_names]
    if study.pwv:
        groups.append(("pwv", [f"pwv.{q.name}_m_s" for q in study.pwv],
                       [f"PWV {q.name} [m/s]" for q in study.pwv]))
    return groups


def plot_histograms(out, table, probe_names, study):
    """hist_<probe>.png: the distribution of each feature over the samples that ran (status ok)."""
    from matplotlib.ticker import MaxNLocator
    ok = [r for r in table if r.get("status") == "ok"]
    paths = []
    for group, columns, labels in _groups(probe_names, study):
        plt, fig, axes = _figure(len(columns), f"{study.name}: {group} ({len(ok)} samples)")
        for ax, c, label in zip(axes, columns, labels):
            v = np.array([r.get(c) for r in ok if isinstance(r.get(c), float)], dtype=float)
            v = v[np.isfinite(v)]
            if v.size:
                ax.hist(v, bins=min(30, max(5, int(np.sqrt(v.size)))), color="tab:blue", alpha=0.8)
            ax.set_xlabel(label)
            ax.set_ylabel("samples")
            ax.ticklabel_format(axis="x", useOffset=False)
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        fig.tight_layout()
        path = Path(out) / f"hist_{_safe(group)}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_sobol(out, sobol, probe_names, study):
    """sobol_<probe>.png: first-order S1 and total ST per parameter, 95 % bootstrap bars."""
    by = {(r["feature"], r["parameter"]): r for r in sobol}
    names = study.parameter_names
    x = np.arange(len(names))
    paths = []
    for group, columns, labels in _groups(probe_names, study):
        plt, fig, axes = _figure(len(columns), f"{study.name}: Sobol' indices at {group}")
        for ax, c, label in zip(axes, columns, labels):
            rows = [by.get((c, p)) for p in names]
            S1 = [r["S1"] if r else math.nan for r in rows]
            ST = [r["ST"] if r else math.nan for r in rows]
            e1 = [r["S1_conf"] if r else 0.0 for r in rows]
            eT = [r["ST_conf"] if r else 0.0 for r in rows]
            ax.bar(x - 0.2, S1, 0.4, yerr=e1, label="S1 (first order)", color="tab:blue", capsize=2)
            ax.bar(x + 0.2, ST, 0.4, yerr=eT, label="ST (total)", color="tab:orange", capsize=2)
            ax.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
            top = np.nanmax(np.array(S1 + ST + [1.0]) + np.array(e1 + eT + [0.0]))
            ax.set_ylim(min(0.0, np.nanmin(S1 + [0.0]) - 0.05), min(1.5, max(1.05, top + 0.05)))
            ax.axhline(0.0, color="k", lw=0.5)
            ax.set_title(label, fontsize=9)
        axes[0].legend(fontsize=7)
        fig.tight_layout()
        path = Path(out) / f"sobol_{_safe(group)}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def png_names(table, probe_names, study) -> list:
    """The files plot_study writes (declared in the folder's manifest before they are)."""
    names = [f"hist_{_safe(g[0])}.png" for g in _groups(probe_names, study)]
    if table.sobol is not None:
        names += [f"sobol_{_safe(g[0])}.png" for g in _groups(probe_names, study)]
    return names


def plot_study(out, table, probe_names, study):
    paths = plot_histograms(out, table, probe_names, study)
    if table.sobol is not None:
        paths += plot_sobol(out, table.sobol, probe_names, study)
    return paths
