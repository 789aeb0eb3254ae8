"""PNG figures of a run and of a co-simulation (matplotlib, Agg backend, atomic writes).

* ``probes.png`` (``probes_2.png``, ...): pressures and flows at the probes, each flow on a
  scale it can be read on (plots.probes), the probes named after their vessel (hemo_fmu.labels);
* ``network.png``: the network as a graph coloured by mean and pulse pressure (plots.network);
* ``space_time.png``: A, P, Q over z and t along one vessel (plots.common).
"""
from .common import (LINE_STYLES, MAX_PLOTTED_LINES, choose_probes, line_styles, plot_space_time,
                     run_title, save_png)
from ..labels import is_generic_name, probe_labels
from .network import network_data, network_graph, plot_network, tree_layout, vessel_pressures
from .probes import (Trace, classic_layout, draw_trace_page, flow_groups, page_file_names,
                     panel_limits, plot_probes, probe_pages, probe_traces)

__all__ = ["LINE_STYLES", "MAX_PLOTTED_LINES", "Trace", "choose_probes", "classic_layout",
           "draw_trace_page", "flow_groups", "is_generic_name", "line_styles", "network_data",
           "network_graph", "page_file_names", "panel_limits", "plot_network", "plot_probes",
           "plot_space_time", "probe_labels", "probe_pages", "probe_traces", "run_title",
           "save_png", "tree_layout", "vessel_pressures"]
