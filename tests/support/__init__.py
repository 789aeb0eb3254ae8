"""Test support, not tests: the small FMUs, scenarios and hosts the test modules share.

* ``fmus``: a heart-driven one-vessel scenario, its built FMUs (the ``fmus`` fixture) and
  the two ways of coupling them (through FMI, and in process);
* ``fmu_host``: one FMU instance driven through fmpy by variable name, with its log;
* ``linear_fmu``: a tiny linear pythonfmu unit and systems of it, for testing a master;
* ``native_fmu_host.py``: a bare ctypes FMI host, run as a script (the FMU binary's tests).
"""
