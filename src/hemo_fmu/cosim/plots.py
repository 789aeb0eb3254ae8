"""results.png of a co-simulation: pressures [mmHg] and flows [mL/s] of the recorded signals."""
from __future__ import annotations

from pathlib import Path

from ..units import MMHG


def _readable_subset(names, limit, choose):
    """At most ``limit`` signals: the port values (``<component>.<port>.P`` / ``.Q``) first,
    spread over them when they are too many, then the others while room is left."""
    ports = [n for n in names if n.endswith((".P", ".Q"))]
    rest = [n for n in names if n not in ports]
    if len(ports) >= limit:
        return choose(ports, limit=limit)
    return ports + choose(rest, limit=limit - len(ports)) if limit > len(ports) + 1 else ports + rest[:limit - len(ports)]


def plot_results(result, path, max_lines=None):
    """Pressures and flows of the recorded signals; above ``max_lines`` (default 8) per panel
    a subset spread over the list, each line with its own colour and dash pattern, the
    legend beside the axes (never cut off)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plots import MAX_PLOTTED_LINES, choose_probes, line_styles, save_png
    max_lines = max_lines or MAX_PLOTTED_LINES

    t = result.t
    period = (result.summary.get("master") or {}).get("period_s")
    keep = slice(None)
    last_beats = bool(period and t[-1] - t[0] > 3.5 * period)
    if last_beats:  # long runs: the last three beats
        keep = t >= t[-1] - 3 * period - 1e-9
    t = t[keep]
    units = {name: info.get("unit") for name, info in result.summary.get("signal_statistics", {}).items()}
    pressures = [c for c in result.columns[1:] if units.get(c) == "Pa"]
    flows = [c for c in result.columns[1:] if units.get(c) == "m3/s"]
    panels = [(pressures, 1.0 / MMHG, "pressure [mmHg]"), (flows, 1e6, "flow [mL/s]")]
    panels = [p for p in panels if p[0]] or [(result.columns[1:], 1.0, "value [SI]")]
    panels = [(_readable_subset(names, max_lines, choose_probes), factor, label, len(names))
              for names, factor, label in panels]
    fig, axes = plt.subplots(len(panels), 1, figsize=(11, 3.2 * len(panels)), sharex=True, squeeze=False)
    for ax, (names, factor, label, n_all) in zip(axes[:, 0], panels):
        for n, (colour, style) in zip(names, line_styles(len(names))):
            ax.plot(t, result[n][keep] * factor, lw=1.0, label=n, color=colour, linestyle=style)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  title=None if len(names) == n_all else f"{len(names)} of {n_all} signals",
                  title_fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    title = result.summary.get("system", "")
    if last_beats:
        title += ": last three beats"
    if not result.complete:
        title += f" ({result.summary.get('status', 'incomplete').upper()})"
    axes[0, 0].set_title(title)
    fig.tight_layout()
    path = Path(path)
    save_png(fig, path, bbox_inches="tight")  # the legend outside the axes stays in
    return path
