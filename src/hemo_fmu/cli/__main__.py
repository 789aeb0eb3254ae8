"""``python -m hemo_fmu.cli ...``: the same as ``hemo-fmu ...``."""
import sys

from .commands import console_main

sys.exit(console_main())
