"""FMI 2.0 co-simulation FMUs (pythonfmu): arterial trees, the heart and the Windkessel.

* ``build_fmu(scenario_path, out_path=None, *, name=None)``: a scenario as a tree FMU;
* ``build_heart(out_path=None, **params)``, ``build_windkessel(out_path=None, **params)``,
  ``build_venous_return(out_path=None, n_inlets=2, **params)``;
* ``build_all(out_dir="fmus", scenarios=None)``: heart, Windkessel and the bundled trees.

``TreeUnit`` is the tree FMU's behaviour without FMI (the in-process twin of
the FMU); the slave classes in ``slaves`` are thin FMI translations of it and
of ``hemo_fmu.lumped``'s models.  See fmus/README.md for every FMU's variables.
"""
from .build import (build_all, build_fmu, build_heart, build_venous_return, build_windkessel,
                    bundled_tree_scenarios, repo_scenarios_dir)
from .tree_unit import TreeUnit

__all__ = ["build_all", "build_fmu", "build_heart", "build_venous_return", "build_windkessel",
           "bundled_tree_scenarios",
           "repo_scenarios_dir", "TreeUnit"]
