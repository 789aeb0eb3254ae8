"""``python -m hemo_fmu.cosim cosim SYSTEM.ssd --out DIR`` / ``... ssp NAME``: the subcommands
without the main CLI (same arguments as ``hemo-fmu cosim`` / ``hemo-fmu ssp``; the command
line lives in hemo_fmu.cli, above this package)."""
import sys

from ..cli.cosim import main

if __name__ == "__main__":
    sys.exit(main())
