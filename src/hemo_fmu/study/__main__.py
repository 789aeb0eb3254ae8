"""``python -m hemo_fmu.study STUDY.toml --out DIR [--workers N | --scheduler ADDRESS] [--plot]``
(the command line lives in hemo_fmu.cli, above this package)."""
import sys

from ..cli.study import main

if __name__ == "__main__":
    sys.exit(main())
