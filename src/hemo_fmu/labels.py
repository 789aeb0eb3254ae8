"""The names a modeller reads in the figures: a probe is named after its vessel.

A probe's label is, in this order: its ``label`` in the scenario (``[[probes]] label``);
its own name when that says something; the name of its vessel when the probe's name is
generic (openBF-style numbers ``v1`` ... ``v33``, ``p7``, ``12``, or the vessel's index).  A
vessel with several generically named probes gets the position after its name
(``aorta @ 25%``).  No matplotlib here: the choice is tested as data.
"""
from __future__ import annotations

import re

# a number, perhaps after a short generic prefix: v1, V12, p3, probe_7, vessel-2, seg4, 17
_GENERIC = re.compile(r"(?:v|p|n|s|seg|segment|vessel|probe|point)?[_\- ]?\d+", re.IGNORECASE)


def is_generic_name(name: str) -> bool:
    """Whether a probe name carries no anatomy: a number with at most a generic prefix."""
    return bool(_GENERIC.fullmatch(name.strip()))


def probe_labels(model) -> dict:
    """{probe name: label} for every probe of ``model`` (see the module's text)."""
    by_vessel = {}
    for p in model.probes:
        if not getattr(p, "label", None) and is_generic_name(p.name):
            by_vessel.setdefault(p.vessel, []).append(p)
    labels = {}
    for p in model.probes:
        own = getattr(p, "label", None)
        if own:
            labels[p.name] = own
        elif not is_generic_name(p.name):
            labels[p.name] = p.name
        elif len(by_vessel[p.vessel]) == 1:
            labels[p.name] = p.vessel
        else:
            length = model.vessel(p.vessel).length
            labels[p.name] = f"{p.vessel} @ {100 * p.position / length:.0f}%"
    return _unique(labels)


def _unique(labels: dict) -> dict:
    """Labels that repeat (a label given twice, a probe named like another's vessel) get
    the probe's name after them, so that no two lines of a legend read the same."""
    seen = {}
    for name, label in labels.items():
        seen.setdefault(label, []).append(name)
    return {name: (f"{label} ({name})" if len(seen[label]) > 1 and label != name else label)
            for name, label in labels.items()}
