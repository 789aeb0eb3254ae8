"""The session-wide FMU fixtures (tests/support/fmus.py) for every test module."""
from support.fmus import native_fmus, python_fmus  # noqa: F401
