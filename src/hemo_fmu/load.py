"""``load_model(path)``: a Model from any model file hemo-fmu reads, chosen by its kind.

A TOML scenario (``hemo_fmu.scenario``) or an openBF YAML model (``hemo_fmu.openbf``);
every other kind of file (a study, an SSP system, an FMU) is a named error that says which
command takes it.  The command line, the studies and the FMU builder all read models here.
"""
from __future__ import annotations


from .errors import ScenarioError
from .filetypes import require_kind
from .model import Model

MODEL_FILES = "a TOML scenario or an openBF YAML model"


def load_model(path, command="load_model") -> Model:
    """The validated Model of a TOML scenario (.toml) or an openBF YAML model (.yaml/.yml):
    a path, or a bundled name as ``hemo-fmu run`` takes it (``"cca"``, ``"boileau2015_cca"``).

    ``command`` names the caller in the error for a file of another kind
    ("this is a study file; `hemo-fmu run` takes a TOML scenario or an openBF YAML model").
    """
    from .paths import resolve_input
    path = resolve_input(path, (".toml", ".yaml", ".yml"))
    require_kind(path, command, ("scenario", "openbf"), MODEL_FILES)
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        from .openbf import load_openbf
        return load_openbf(path)
    if suffix != ".toml":
        raise ScenarioError(path, "file", f"unknown model type {path.suffix!r}",
                            "give a .toml scenario or an openBF .yaml model")
    from .scenario import load_scenario
    return load_scenario(path)
