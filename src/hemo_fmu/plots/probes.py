"""probes.png: pressures [mmHg] and flows [mL/s] at the probes, each flow on a scale it can be read on.

A network's flows span three decades (the aorta's 470 mL/s, a cerebral artery's 1 mL/s):
one axes flattens the small ones to a line.  The probes are sorted by their peak |Q| and
cut into groups (``flow_groups``) whose peaks are within ``GROUP_RATIO`` of the group's
largest, at most ``GROUP_SIZE`` each; each group is one row of the figure, its pressures
(left, one scale for the whole page) beside its flows (right, the group's own scale).
When one group holds every probe (a single vessel, the CCA, the aortic bifurcation) the
figure is the classic one: pressures above flows, one legend.  More rows than
``MAX_ROWS`` go on further pages (``probes_2.png``, ...), at most ``MAX_PAGES`` of them
(beyond, a subset spread over the probes, the title says how many).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .common import MAX_PLOTTED_LINES, choose_probes, line_styles, plt, run_title, save_png
from ..units import MMHG

GROUP_RATIO = 4.0  # the peak |Q| of a row's smallest probe is at least 1/4 of its largest
GROUP_SIZE = 5  # lines per row (one legend of five reads at a glance)
MAX_ROWS = 8  # rows per page
MAX_PAGES = 4
# flows below this share of the largest peak are one "about zero" scale (a row of their own)
ZERO_SHARE = 1e-3


@dataclass
class Trace:
    """One probe (or one co-simulation port) as drawn: P [mmHg] and Q [mL/s] over ``t``."""
    name: str  # the column's name (probes.csv, results.csv)
    label: str  # what the legend says
    P: np.ndarray | None
    Q: np.ndarray | None

    @property
    def flow_scale(self) -> float:
        """The peak |Q| [mL/s] (0 without a flow)."""
        return float(np.max(np.abs(self.Q))) if self.Q is not None and self.Q.size else 0.0


def probe_traces(result, labels=None, chosen=None):
    """The run's probes as Traces (the ``chosen`` ones, [output] plot_probes, if given)."""
    labels = labels or {}
    names = [n for n in chosen if n in result.probe_names] if chosen else list(result.probe_names)
    out = []
    for name in names:
        k = result.probe_names.index(name)
        out.append(Trace(name, labels.get(name, name), result.samples[:, k, 0] / MMHG,
                         result.samples[:, k, 1] * 1e6))
    return out


def flow_groups(traces, ratio=GROUP_RATIO, size=GROUP_SIZE):
    """The traces sorted by peak |Q| (largest first, ties in their own order) and cut into
    groups: a group takes the next trace while that one's peak is at least 1/``ratio`` of
    the group's first, and it has fewer than ``size``."""
    if not traces:
        return []
    top = max(t.flow_scale for t in traces)
    floor = top * ZERO_SHARE

    def scale(t):
        return max(t.flow_scale, floor)
    order = sorted(traces, key=lambda t: -scale(t))
    groups = [[order[0]]]
    for t in order[1:]:
        g = groups[-1]
        if len(g) < size and scale(g[0]) <= ratio * scale(t) * (1 + 1e-12):
            g.append(t)
        else:
            groups.append([t])
    return groups


def panel_limits(arrays, pad=0.06):
    """(low, high) holding every value of ``arrays`` with a margin of ``pad`` of the span
    (a flat line: +-1 around it, or +-5 %)."""
    values = [np.asarray(a, dtype=float) for a in arrays if a is not None and np.size(a)]
    if not values:
        return (-1.0, 1.0)
    lo = min(float(np.nanmin(v)) for v in values)
    hi = max(float(np.nanmax(v)) for v in values)
    span = hi - lo
    if span <= 1e-12 * max(1.0, abs(hi)):
        half = 0.05 * abs(hi) or 1.0
        return (lo - half, hi + half)
    return (lo - pad * span, hi + pad * span)


def probe_pages(traces, rows=MAX_ROWS, pages=MAX_PAGES):
    """The figure's pages, each a list of groups (rows); (pages, traces drawn).  Beyond
    ``rows`` x ``pages`` rows a subset spread over the traces is drawn."""
    groups = flow_groups(traces)
    drawn = list(traces)
    while len(groups) > rows * pages and len(drawn) > 1:
        keep = set(choose_probes([t.name for t in drawn], limit=max(1, int(len(drawn) * 0.9))))
        drawn = [t for t in drawn if t.name in keep]
        groups = flow_groups(drawn)
    if not groups:
        return [], drawn
    n_pages = math.ceil(len(groups) / rows)
    per_page = math.ceil(len(groups) / n_pages)  # balanced: 17 + 16 rows, not 30 + 3
    return [groups[k:k + per_page] for k in range(0, len(groups), per_page)], drawn


def page_file_names(stem, n_pages):
    """probes.png, probes_2.png, ...: the first page keeps the name it always had."""
    return [f"{stem}.png"] + [f"{stem}_{k}.png" for k in range(2, n_pages + 1)]


def classic_layout(pages) -> bool:
    """One page of one group of at most MAX_PLOTTED_LINES: pressures above flows, as always."""
    return len(pages) == 1 and len(pages[0]) == 1 and len(pages[0][0]) <= MAX_PLOTTED_LINES


def plot_probes(result, path, title=None, chosen=None, labels=None, page=0):
    """Page ``page`` of probes.png for a run (``labels``: hemo_fmu.labels.probe_labels)."""
    traces = probe_traces(result, labels, chosen)
    pages, drawn = probe_pages(traces)
    head = run_title(result, title)
    if len(drawn) < len(result.probe_names):
        head += f" ({len(drawn)} of {len(result.probe_names)} probes)"
    draw_trace_page(result.times, pages, page, path, head)


def draw_trace_page(t, pages, page, path, title, xlabel="t [s]"):
    """One page of traces (``probe_pages``) written to ``path``."""
    if not pages:
        fig, ax = plt.subplots(figsize=(6, 2))
        ax.text(0.5, 0.5, "no probes", ha="center", va="center")
        ax.set_axis_off()
        ax.set_title(title)
        save_png(fig, path)
        return
    if classic_layout(pages):
        _draw_classic(t, pages[0][0], path, title, xlabel)
        return
    _draw_rows(t, pages, page, path, title, xlabel)


def _draw_classic(t, traces, path, title, xlabel):
    fig, (ax_p, ax_q) = plt.subplots(2, 1, figsize=(9.5, 6), sharex=True)
    for tr, (colour, style) in zip(traces, line_styles(len(traces))):
        kw = dict(color=colour, linestyle=style, label=tr.label)
        if tr.P is not None:
            ax_p.plot(t, tr.P, **kw)
        if tr.Q is not None:
            ax_q.plot(t, tr.Q, **kw)
    ax_p.set_ylabel("P [mmHg]")
    ax_q.set_ylabel("Q [mL/s]")
    ax_q.set_xlabel(xlabel)
    ax_p.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax_p.set_title(title)
    fig.tight_layout()
    save_png(fig, path, bbox_inches="tight")


def _draw_rows(t, pages, page, path, title, xlabel):
    groups = pages[page]
    n = len(groups)
    fig, axes = plt.subplots(n, 2, figsize=(12.5, 1.75 * n + 1.0), sharex=True, squeeze=False)
    p_lim = panel_limits([tr.P for g in groups for tr in g])
    for row, group in enumerate(groups):
        ax_p, ax_q = axes[row]
        for tr, (colour, style) in zip(group, line_styles(len(group))):
            kw = dict(color=colour, linestyle=style, lw=1.2)
            if tr.P is not None:
                ax_p.plot(t, tr.P, **kw)
            if tr.Q is not None:
                ax_q.plot(t, tr.Q, label=tr.label, **kw)
        ax_p.set_ylim(*p_lim)
        ax_q.set_ylim(*panel_limits([tr.Q for tr in group]))
        ax_q.axhline(0.0, color="0.6", lw=0.6, zorder=0)
        ax_p.set_ylabel("P [mmHg]", fontsize="small")
        ax_q.set_ylabel("Q [mL/s]", fontsize="small")
        for ax in (ax_p, ax_q):
            ax.tick_params(labelsize="small")
            ax.grid(alpha=0.3)
        # the legend names the row's lines: one per row, beside its flows
        handles = [plt.Line2D([], [], color=c, linestyle=s, lw=1.2)
                   for c, s in line_styles(len(group))]
        ax_q.legend(handles, [tr.label for tr in group], fontsize="small", loc="upper left",
                    bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, frameon=False)
    axes[0, 0].set_title("pressure (one scale on the page)", fontsize="small")
    axes[0, 1].set_title("flow (each row its own scale)", fontsize="small")
    axes[-1, 0].set_xlabel(xlabel)
    axes[-1, 1].set_xlabel(xlabel)
    note = f", page {page + 1} of {len(pages)}" if len(pages) > 1 else ""
    fig.tight_layout()
    # above the axes (the tight bounding box takes it in): never over the column titles
    fig.suptitle(f"{title}: probes by peak flow{note}", y=1.0, va="bottom")
    save_png(fig, path, bbox_inches="tight")
