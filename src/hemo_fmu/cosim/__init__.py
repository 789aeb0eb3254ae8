"""Co-simulation of FMI 2.0 FMUs described as SSP 1.0 systems, over fmpy.

* ``run_cosim(ssd_path, out_dir, plot=False, progress=None)``: validate, run, write
  results.csv / summary.json (see run.py);
* ``load_system(ssd_path)``: read and check a system (named SSPErrors, nothing runs);
* ``read_ssd`` / ``write_ssd`` / ``read_ssv`` / ``write_ssv``: SSP 1.0 files (ssp.py);
* ``Master``: the fixed-step Jacobi / Gauss-Seidel master with extrapolation and
  iteration with rollback (master.py);

This package knows SSP files and FMUs only: the project's own systems (``write_ssp``) and
the monolithic reference they are checked against live in ``hemo_fmu.systems``, above it.
"""
from .errors import (CapabilityError, ConnectorKindError, CosimError, DuplicateConnectionError,
                     FMUFailure, MasterSettingsError, MissingFMUError, MissingParameterSetError,
                     SSDSyntaxError, SSPError, TypeMismatchError, UnconnectedInputError,
                     UnknownComponentError, UnknownConnectorError, UnknownParameterError)
from .master import Master
from .run import CosimResult, run_cosim
from .ssp import (Component, Connection, Connector, MasterSettings, Parameter, ParameterBinding,
                  System, read_ssd, read_ssv, write_ssd, write_ssv)
from .validate import ValidatedSystem, load_system, validate

__all__ = [
    "run_cosim", "load_system", "validate", "read_ssd", "write_ssd", "read_ssv", "write_ssv",
    "Master", "CosimResult", "ValidatedSystem", "System", "Component", "Connection", "Connector",
    "MasterSettings", "Parameter", "ParameterBinding",
    "SSPError", "SSDSyntaxError", "MissingFMUError", "MissingParameterSetError",
    "UnknownComponentError", "UnknownConnectorError", "TypeMismatchError", "ConnectorKindError",
    "DuplicateConnectionError", "UnconnectedInputError", "UnknownParameterError",
    "MasterSettingsError", "CapabilityError", "CosimError", "FMUFailure",
]
