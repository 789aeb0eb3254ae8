"""The project's own co-simulation systems, above the FMU builders and the master.

* ``bundled``: the bundled SSP systems (heart -> tree -> Windkessels (-> venous return)),
  ``write_ssp`` / ``write_ssp_archive`` (their .ssd and .ssp), building their FMUs;
* ``monolithic``: the same units coupled directly in one process, without FMI, the
  reference the co-simulation converges to as the macro step shrinks.

``hemo_fmu.cosim`` knows nothing of these: it reads and runs any SSP system.
"""
from .bundled import BUNDLED_SYSTEMS, bundled_system, write_ssp, write_ssp_archive

__all__ = ["BUNDLED_SYSTEMS", "bundled_system", "write_ssp", "write_ssp_archive"]
