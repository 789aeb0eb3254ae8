"""The project's own co-simulation systems, above the FMU builders and the master.

* ``bundled``: the bundled SSP systems (heart -> tree -> Windkessels (-> venous return)),
  ``write_ssp`` / ``write_ssp_archive`` (their .ssd and .ssp), building their FMUs;
* ``monolithic``: the same units coupled directly in one process, without FMI, the
  reference the co-simulation converges to as the macro step shrinks;
* ``registry``: the bundled systems' definitions by name (no numpy: ``hemo-fmu scenarios``);
* ``cache``: their FMUs and .ssd in the user cache, for ``hemo-fmu cosim NAME`` and studies.

``hemo_fmu.cosim`` knows nothing of these: it reads and runs any SSP system.  The names below load ``bundled`` on first use (``hemo_fmu.systems.registry`` alone loads no
solver code).
"""
from .registry import BUNDLED_SYSTEMS, bundled_system

__all__ = ["BUNDLED_SYSTEMS", "bundled_system", "write_ssp", "write_ssp_archive"]


def __getattr__(name):
    if name in ("write_ssp", "write_ssp_archive"):
        from . import bundled
        return getattr(bundled, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
