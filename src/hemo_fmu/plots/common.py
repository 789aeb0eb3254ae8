"""What every figure shares: the Agg backend, line styles, titles, the atomic PNG write; and the
space-time maps of one vessel (the review's single-vessel figure)."""
from __future__ import annotations

import itertools

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..manifest import atomic_write  # noqa: E402
from ..units import MMHG  # noqa: E402

# more lines than this in one axes cannot be told apart: plot a chosen subset instead
MAX_PLOTTED_LINES = 8
LINE_STYLES = ("-", "--", "-.", ":")


def line_styles(n):
    """n (colour, line style) pairs, all distinct: 10 tab10 colours x 4 dash patterns."""
    colours = plt.get_cmap("tab10").colors
    pairs = [(c, s) for s, c in itertools.product(LINE_STYLES, colours)]
    return [pairs[k % len(pairs)] for k in range(n)]


def choose_probes(names, chosen=None, limit=MAX_PLOTTED_LINES):
    """The probes to draw: ``chosen`` ([output] plot_probes) if given, all of them up to
    ``limit``, else ``limit`` spread evenly over the list (first and last included)."""
    if chosen:
        return [n for n in chosen if n in names]
    if len(names) <= limit:
        return list(names)
    step = (len(names) - 1) / (limit - 1)
    return [names[round(k * step)] for k in range(limit)]


def run_title(result, name=None):
    """'<scenario>: last cycle (cycle 12)' / '..., NOT converged' / '<scenario>: whole run'."""
    head = f"{name}: " if name else ""
    if getattr(result, "interrupted", False):
        return head + f"interrupted after {result.cycles} cycles (last complete one shown)"
    if not result.periodic:
        return head + "whole run"
    state = "" if result.converged else ", NOT converged"
    return head + f"last cycle (cycle {result.cycles}{state})"


def plot_space_time(fields, path, title=None):
    """Maps of A [cm^2], P [mmHg], Q [mL/s] over z [cm] and t [s] along one vessel."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=True)
    extent = [fields["z"][0] * 100, fields["z"][-1] * 100, fields["t"][0], fields["t"][-1]]
    for ax, key, scale, label in zip(axes, ("A", "P", "Q"), (1e4, 1 / MMHG, 1e6),
                                     ("A [cm$^2$]", "P [mmHg]", "Q [mL/s]")):
        im = ax.imshow(fields[key] * scale, aspect="auto", origin="lower", extent=extent,
                       cmap="viridis", interpolation="nearest")
        fig.colorbar(im, ax=ax, label=label)
        ax.set_xlabel("z [cm]")
        ax.set_title(f"{label.split(' ')[0]} in {fields['vessel']}")
    axes[0].set_ylabel("t [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    save_png(fig, path)


def save_png(fig, path, **kw):
    """Write ``fig`` to ``path`` as the manifest writes every file (hemo_fmu.manifest.atomic_write):
    through a temporary file, so a full disk or a Ctrl-C leaves no half-written PNG, and a
    refused write is one WriteError line.  The figure is closed whatever happens."""
    try:
        # format given: the temporary name does not end in .png
        atomic_write(path, produce=lambda tmp: fig.savefig(tmp, format="png", dpi=110, **kw))
    finally:
        plt.close(fig)
