"""The figures of a co-simulation.

* ``results.png``: the system's pressures [mmHg] and flows [mL/s] (heart, ports,
  Windkessels: every recorded signal that is not a tree probe), the last three beats of a
  long run; flows in one panel per scale (plots.probes.flow_groups), so a 5 mL/s outlet is
  read beside the 600 mL/s aortic inflow.
* ``probes.png`` (``probes_2.png``, ...), when the tree's probes are recorded (the default,
  cosim/record.py): the last beat at each probe as ``hemo-fmu run`` draws it, named after
  the vessels (summary.json ``signal_labels``), each row of flows on its own scale.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..units import MMHG

MAX_FLOW_PANELS = 4


def _readable_subset(names, limit, choose):
    """At most ``limit`` signals: the port values (``<component>.<port>.P`` / ``.Q``) first,
    spread over them when they are too many, then the others while room is left."""
    ports = [n for n in names if n.endswith((".P", ".Q"))]
    rest = [n for n in names if n not in ports]
    if len(ports) >= limit:
        return choose(ports, limit=limit)
    return ports + choose(rest, limit=limit - len(ports)) if limit > len(ports) + 1 else ports + rest[:limit - len(ports)]


def probe_prefixes(result) -> list:
    """``<component>.<probe variable>`` of the recorded probe signals, in column order."""
    labels = result.summary.get("signal_labels") or {}
    out = []
    for c in result.columns[1:]:
        if c in labels and c.endswith((".P", ".Q")) and c[:-2] not in out:
            out.append(c[:-2])
    return out


def _window(result, beats):
    """(rows kept, whether they are the last ``beats`` beats of a longer run)."""
    t = result.t
    period = (result.summary.get("master") or {}).get("period_s")
    if period and len(t) and t[-1] - t[0] > (beats + 0.5) * period:
        return t >= t[-1] - beats * period - 1e-9, True
    return np.ones(len(t), dtype=bool), False


def probe_traces(result):
    """The recorded probes as plots.probes.Trace over the last beat."""
    from ..plots.probes import Trace
    keep, _ = _window(result, 1)
    labels = result.summary.get("signal_labels") or {}
    traces = []
    for prefix in probe_prefixes(result):
        P = result[prefix + ".P"][keep] / MMHG if prefix + ".P" in result.columns else None
        Q = result[prefix + ".Q"][keep] * 1e6 if prefix + ".Q" in result.columns else None
        label = labels.get(prefix + ".P") or labels.get(prefix + ".Q") or prefix
        traces.append(Trace(prefix, label, P, Q))
    return traces


def figure_names(result) -> list:
    """results.png, then the probe pages (none when no probe is recorded)."""
    from ..plots.probes import page_file_names, probe_pages
    pages, _ = probe_pages(probe_traces(result))
    return ["results.png"] + (page_file_names("probes", len(pages)) if pages else [])


def flow_panels(names, flows, limit=MAX_FLOW_PANELS):
    """The flow signals cut into panels of one scale (at most ``limit``: the smallest
    groups join the last one)."""
    from ..plots.probes import Trace, flow_groups
    groups = flow_groups([Trace(n, n, None, q) for n, q in zip(names, flows)], size=8)
    if len(groups) > limit:
        groups = groups[:limit - 1] + [[t for g in groups[limit - 1:] for t in g]]
    return [[t.name for t in g] for g in groups]


def plot_results(result, path, max_lines=None):
    """results.png into ``path`` and the probe pages beside it; the paths written."""
    from ..plots.probes import draw_trace_page, page_file_names, probe_pages
    path = Path(path)
    written = [_plot_system(result, path, max_lines)]
    traces = probe_traces(result)
    pages, drawn = probe_pages(traces)
    _, last_beats = _window(result, 1)
    title = result.summary.get("system", "") + (": last beat" if last_beats else "")
    if len(drawn) < len(traces):
        title += f" ({len(drawn)} of {len(traces)} probes)"
    if not result.complete:
        title += f" ({result.summary.get('status', 'incomplete').upper()})"
    if pages:
        for k, name in enumerate(page_file_names("probes", len(pages))):
            draw_trace_page(result.t[_window(result, 1)[0]], pages, k, path.parent / name, title)
            written.append(path.parent / name)
    return written[0] if len(written) == 1 else written


def _plot_system(result, path, max_lines=None):
    """Pressures and flows of the recorded signals that are not probes; above ``max_lines``
    (default 8) per panel a subset spread over the list, each line with its own colour and
    dash pattern, the legend beside the axes (never cut off); one flow panel per scale."""
    from ..plots import MAX_PLOTTED_LINES, choose_probes, line_styles, save_png
    from ..plots.common import plt
    from ..plots.probes import panel_limits
    max_lines = max_lines or MAX_PLOTTED_LINES

    keep, last_beats = _window(result, 3)
    t = result.t[keep]
    probes = {p + q for p in probe_prefixes(result) for q in (".P", ".Q")}
    units = {name: info.get("unit") for name, info in result.summary.get("signal_statistics", {}).items()}
    signals = [c for c in result.columns[1:] if c not in probes] or list(result.columns[1:])
    pressures = [c for c in signals if units.get(c) == "Pa"]
    flows = [c for c in signals if units.get(c) == "m3/s"]
    panels = [(pressures, 1.0 / MMHG, "pressure [mmHg]")] if pressures else []
    if flows:
        kept = _readable_subset(flows, max_lines * MAX_FLOW_PANELS, choose_probes)
        groups = flow_panels(kept, [result[n][keep] * 1e6 for n in kept])
        panels += [(g, 1e6, "flow [mL/s]") for g in groups]
    panels = panels or [(signals, 1.0, "value [SI]")]
    panels = [(_readable_subset(names, max_lines, choose_probes), factor, label, len(names))
              for names, factor, label in panels]
    heights = [3.2 if label.startswith("pressure") or len(panels) <= 2 else 2.3 for _, _, label, _ in panels]
    fig, axes = plt.subplots(len(panels), 1, figsize=(11, sum(heights)), sharex=True, squeeze=False,
                             gridspec_kw={"height_ratios": heights})
    for ax, (names, factor, label, n_all) in zip(axes[:, 0], panels):
        for n, (colour, style) in zip(names, line_styles(len(names))):
            ax.plot(t, result[n][keep] * factor, lw=1.0, label=n, color=colour, linestyle=style)
        if label.startswith("flow"):
            ax.set_ylim(*panel_limits([result[n][keep] * factor for n in names]))
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  title=None if len(names) == n_all else f"{len(names)} of {n_all} signals",
                  title_fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    title = result.summary.get("system", "")
    if last_beats:
        title += ": last three beats"
    if probes:
        title += " (the probes: probes.png)"
    if not result.complete:
        title += f" ({result.summary.get('status', 'incomplete').upper()})"
    axes[0, 0].set_title(title)
    fig.tight_layout()
    save_png(fig, path, bbox_inches="tight")  # the legend outside the axes stays in
    return path
