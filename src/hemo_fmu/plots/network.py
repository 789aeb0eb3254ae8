"""network.png: the network drawn as a graph, each vessel coloured by its pressure.

Vessels are the edges, junctions (and stenoses, and free ends: the ports) the nodes.  The
layout needs no geometry: a breadth-first tree from the inlet (``network_graph``,
``tree_layout``), each vessel a horizontal bar from its parent junction's column to its
own, leaves one row apart, a junction halfway between its first and last branch.  A
vessel that closes a loop (the circle of Willis) is a straight line between two junctions
already placed.  Two panels: the mean pressure and the pulse pressure (max - min) of the
last cycle at each vessel's midpoint [mmHg], each with its colour bar.
``network_data`` is what the drawing draws, as data (the tests read it, not pixels).
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import numpy as np

from ..model import DISTAL, PROXIMAL
from ..units import MMHG

QUANTITIES = ("mean", "pulse")
TITLES = {"mean": "mean pressure [mmHg]", "pulse": "pulse pressure (max - min) [mmHg]"}
CMAP = "viridis"


@dataclass
class NetworkGraph:
    nodes: list  # node ids, in the order met
    kind: dict  # node id -> "junction" | "stenosis" | "port" | "end"
    edges: list  # (vessel, proximal node, distal node): one per vessel, in the model's order
    root: str
    names: dict = field(default_factory=dict)  # node id -> what it is called (port, junction)
    size: dict = field(default_factory=dict)  # vessel -> rest area at its midpoint [m^2]


def _end_node(model, vessel, end, at_junction, ports):
    key = (vessel, end)
    if key in at_junction:
        return at_junction[key]
    if key in ports:
        return f"port:{ports[key]}"
    return f"end:{vessel}:{end}"


def network_graph(model) -> NetworkGraph:
    """The model as a graph: one edge per vessel between the nodes of its two ends (a
    junction or stenosis they share, else the port there, else a free end)."""
    at_junction, kind, names = {}, {}, {}
    for j in model.junctions:
        node = f"junction:{j.name}"
        kind[node], names[node] = "junction", j.name
        for vessel, end in j.ends:
            at_junction[(vessel, end)] = node
    for s in model.stenoses:
        node = f"stenosis:{s.name}"
        kind[node], names[node] = "stenosis", s.name
        for vessel, end in s.ends:
            at_junction[(vessel, end)] = node
    ports = {(p.vessel, p.end): p.name for p in model.ports}
    edges, nodes = [], []
    for v in model.vessels:
        a = _end_node(model, v.name, PROXIMAL, at_junction, ports)
        b = _end_node(model, v.name, DISTAL, at_junction, ports)
        edges.append((v.name, a, b))
        for n in (a, b):
            if n not in kind:
                kind[n] = "port" if n.startswith("port:") else "end"
                names[n] = n.split(":", 1)[1]
            if n not in nodes:
                nodes.append(n)
    root = _root(model, edges)
    size = {v.name: float(np.asarray(v.A0_at(np.array([0.5 * v.length])))[0]) for v in model.vessels}
    return NetworkGraph(nodes=nodes, kind=kind, edges=edges, names=names, size=size,
                        root=root if root in kind and root in nodes else edges[0][1])


def _root(model, edges):
    """The inlet: the first flow or pressure port, else the first port at a proximal end,
    else the first vessel's proximal end."""
    for kinds in (("flow", "pressure"), None):
        for p in model.ports:
            if (kinds is None and p.end == PROXIMAL) or (kinds is not None and p.kind in kinds):
                return f"port:{p.name}"
    return edges[0][1]


@dataclass
class TreeLayout:
    pos: dict  # node -> (x, y): x the depth in vessels from the inlet, y the row
    parent_edge: dict  # node -> (vessel, parent node) of the breadth-first tree
    loops: list  # vessels outside the tree (closing a loop), in the model's order
    rows: int  # leaves (rows used)
    depth: int


def tree_layout(graph: NetworkGraph) -> TreeLayout:
    """A spanning tree grown from ``graph.root`` (another root for each part not connected),
    each step taking the vessel that leaves the tree along its own direction (proximal to
    distal; against it only when nothing else is left) and, of those, the widest: where two
    vessels lead to one junction the main supply is the tree's and the thinner (the circle's
    communicating arteries) is a ``loop``.  Leaves one row apart in the order met, each inner
    node halfway between its first and last child, x the depth in vessels."""
    out = {n: [] for n in graph.nodes}  # (vessel, other end, along the vessel's direction)
    for k, (vessel, a, b) in enumerate(graph.edges):
        out[a].append((k, vessel, b, True))
        if b != a:
            out[b].append((k, vessel, a, False))
    size = graph.size or {}
    depth, parent_edge, children, tree_vessels = {}, {}, {n: [] for n in graph.nodes}, set()
    roots = []
    for start in [graph.root] + graph.nodes:
        if start in depth:
            continue
        roots.append(start)
        depth[start] = 0
        frontier = []

        def offer(n):
            for k, vessel, m, along in out[n]:
                if m not in depth:  # along the vessel first, then the larger vessel, then model order
                    heapq.heappush(frontier, (0 if along else 1, -size.get(vessel, 0.0), k, vessel, n, m))
        offer(start)
        while frontier:
            *_, vessel, n, m = heapq.heappop(frontier)
            if m in depth:
                continue
            depth[m] = depth[n] + 1
            parent_edge[m] = (vessel, n)
            children[n].append(m)
            tree_vessels.add(vessel)
            offer(m)
    pos, row = {}, 0
    for r in roots:  # depth-first, children in the order met: leaves get the rows
        stack = [(r, False)]
        while stack:
            n, expanded = stack.pop()
            if not children[n]:
                pos[n] = (float(depth[n]), float(row))
                row += 1
            elif not expanded:
                stack.append((n, True))
                stack.extend((c, False) for c in reversed(children[n]))
            else:
                ys = [pos[c][1] for c in children[n]]
                pos[n] = (float(depth[n]), 0.5 * (ys[0] + ys[-1]))
    loops = [v for v, _, _ in graph.edges if v not in tree_vessels]
    return TreeLayout(pos=pos, parent_edge=parent_edge, loops=loops, rows=row,
                      depth=max(depth.values()) if depth else 0)


def last_cycle_rows(result, period=None):
    """The rows of the last cycle: a periodic run's window without its closing sample (it
    repeats the first); a transient run's last ``period`` seconds (all of it if shorter)."""
    t = result.times
    if result.periodic:
        return slice(0, max(1, len(t) - 1))
    if period and len(t) and t[-1] - t[0] > period:
        return np.flatnonzero(t >= t[-1] - period + 1e-12)
    return slice(None)


def vessel_pressures(result, model) -> dict:
    """{vessel: {"mean": ..., "pulse": ...}} [mmHg] over the last cycle at each vessel's
    midpoint (RunResult.vessel_samples); a result without them uses a probe on the vessel
    (the first), and a vessel with neither is left out."""
    rows = last_cycle_rows(result, model.run.period)
    series = {}
    vs = getattr(result, "vessel_samples", None)
    if vs is not None and vs.shape[1] == len(model.vessels):
        for k, v in enumerate(model.vessels):
            series[v.name] = vs[rows, k, 0]
    else:
        for p in model.probes:
            if p.vessel not in series:
                series[p.vessel] = result.samples[rows, result.probe_names.index(p.name), 0]
    return {name: {"mean": float(np.mean(P)) / MMHG, "pulse": float(np.ptp(P)) / MMHG}
            for name, P in series.items() if np.size(P)}


def network_data(model, result, quantity="mean", graph=None, layout=None) -> dict:
    """What a panel of network.png draws: ``segments`` [(vessel, [(x, y), ...] the bar's
    points, value [mmHg] or None, RGBA colour, "tree" | "loop")], one per vessel;
    ``connectors`` (the grey lines of the junctions); ``nodes`` {id: (x, y, kind)};
    ``limits`` (vmin, vmax) of the colour bar."""
    import matplotlib
    graph = graph or network_graph(model)
    layout = layout or tree_layout(graph)
    values = {k: v[quantity] for k, v in vessel_pressures(result, model).items()}
    known = list(values.values())
    lo, hi = (min(known), max(known)) if known else (0.0, 1.0)
    if hi - lo < 1e-9:
        lo, hi = lo - 0.5, hi + 0.5
    norm = matplotlib.colors.Normalize(vmin=lo, vmax=hi)
    cmap = matplotlib.colormaps[CMAP]
    pos = layout.pos
    segments, connectors = [], []
    for vessel, a, b in graph.edges:
        value = values.get(vessel)
        colour = tuple(cmap(norm(value))) if value is not None else (0.6, 0.6, 0.6, 1.0)
        child = next((n for n in (b, a) if layout.parent_edge.get(n, (None,))[0] == vessel), None)
        if child is None:  # a loop: an arc between the two junctions already placed
            segments.append((vessel, loop_arc(pos[a], pos[b]), value, colour, "loop"))
            continue
        parent = layout.parent_edge[child][1]
        (xp, yp), (xc, yc) = pos[parent], pos[child]
        segments.append((vessel, [(xp, yc), (xc, yc)], value, colour, "tree"))
        if yc != yp:
            connectors.append([(xp, yp), (xp, yc)])
    nodes = {n: (pos[n][0], pos[n][1], graph.kind[n]) for n in graph.nodes}
    return {"segments": segments, "connectors": connectors, "nodes": nodes, "limits": (lo, hi),
            "quantity": quantity, "rows": layout.rows, "depth": layout.depth,
            "names": graph.names}


def loop_arc(a, b, n=25):
    """Points of a quadratic arc from ``a`` to ``b`` bulging to the right of the line (to
    larger x when the two are in one column): a loop's vessel is told from the junctions'
    straight connectors it would otherwise lie on."""
    (xa, ya), (xb, yb) = a, b
    dx, dy = xb - xa, yb - ya
    length = max(1e-9, float(np.hypot(dx, dy)))
    nx, ny = dy / length, -dx / length  # a normal; pointed to larger x
    if nx < 0 or (nx == 0 and ny < 0):
        nx, ny = -nx, -ny
    bulge = 0.22 + 0.04 * length
    cx, cy = 0.5 * (xa + xb) + bulge * nx, 0.5 * (ya + yb) + bulge * ny
    s = np.linspace(0.0, 1.0, n)[:, None]
    pts = (1 - s) ** 2 * np.array([xa, ya]) + 2 * s * (1 - s) * np.array([cx, cy]) + s ** 2 * np.array([xb, yb])
    return [tuple(map(float, p)) for p in pts]


def plot_network(model, result, path, title=None):
    """network.png: the graph twice, coloured by mean and by pulse pressure (mmHg bars)."""
    import matplotlib
    from matplotlib import patheffects
    from matplotlib.collections import LineCollection

    from .common import plt, run_title, save_png
    graph = network_graph(model)
    layout = tree_layout(graph)
    n = len(graph.edges)
    font = 8 if n <= 20 else 6.5 if n <= 45 else 5.5
    # a column holds its longest name (at ~0.6 em a character), the rows the font's height
    longest = max(len(v) for v, _, _ in graph.edges)
    column = max(1.0, 0.6 * longest * font / 72 + 0.15)
    width = float(np.clip(column * (layout.depth + 1), 7.0, 30.0))
    height = float(np.clip(0.24 * (layout.rows + 1) * (font / 6.5), 2.2, 14.0))
    port_names = n <= 40
    fig, axes = plt.subplots(2, 1, figsize=(width + 1.6, 2 * height + 1.0), squeeze=False)
    for ax, quantity in zip(axes[:, 0], QUANTITIES):
        data = network_data(model, result, quantity, graph, layout)
        ax.add_collection(LineCollection(data["connectors"], colors="0.55", linewidths=0.8, zorder=1))
        for vessel, pts, value, colour, how in data["segments"]:
            xs, ys = zip(*pts)
            ax.plot(xs, ys, color=colour, lw=4.0 if how == "tree" else 2.5, solid_capstyle="butt",
                    linestyle="-" if how == "tree" else (0, (3, 1)), zorder=2)
            text = vessel if value is not None else f"{vessel} (no value)"
            if how == "tree":  # above the middle of its bar
                ax.annotate(text, (0.5 * (xs[0] + xs[-1]), ys[0]), xytext=(0, 3.5),
                            textcoords="offset points", ha="center", va="bottom", fontsize=font,
                            zorder=3)
            else:  # along the arc, a third of the way, with a white outline over what it crosses
                at = pts[len(pts) // 3]
                ax.annotate(text, at, xytext=(3, 0), textcoords="offset points", ha="left",
                            va="center", fontsize=font, zorder=4, style="italic",
                            path_effects=[patheffects.withStroke(linewidth=2.0, foreground="white")])
        for node, (x, y, kind) in data["nodes"].items():
            if kind == "port":
                ax.plot(x, y, marker="o", ms=3.5, color="0.25", zorder=3)
                if port_names:  # (a large network's port names are its vessels' again)
                    ax.annotate(data["names"][node], (x, y), xytext=(4, -1), textcoords="offset points",
                                ha="left", va="top", fontsize=font - 1, color="0.35")
            elif kind == "stenosis":
                ax.plot(x, y, marker="X", ms=6, color="crimson", zorder=3)
        lo, hi = data["limits"]
        mappable = matplotlib.cm.ScalarMappable(norm=matplotlib.colors.Normalize(lo, hi), cmap=CMAP)
        fig.colorbar(mappable, ax=ax, label=TITLES[quantity], fraction=0.04, pad=0.01)
        ax.set_xlim(-0.3, layout.depth + 0.9)
        ax.set_ylim(layout.rows - 0.4, -0.9)  # the first branch on top
        ax.set_axis_off()
        ax.set_title(f"{TITLES[quantity].split(' [')[0]}, vessel midpoints", fontsize="medium")
    n_loops = len(layout.loops)
    loops = f"; dashed: {n_loops} vessel{'s' if n_loops != 1 else ''} closing a loop" if n_loops else ""
    fig.suptitle(f"{run_title(result, title)}: {n} vessels from {graph.names[graph.root]}{loops}")
    fig.tight_layout()
    save_png(fig, path)
