"""Ships the repository's scenarios/ inside the wheel as hemo_fmu/scenarios (package data).

The scenarios stay at the top of the checkout, where the README and the .ssd files refer to
them; this build step copies them into the package so that an installed hemo-fmu can run
``hemo-fmu run cca`` from any directory.  Everything else is in pyproject.toml.
"""
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

SCENARIO_FILES = ("*.toml", "*.ssd", "data/**/*")


class build_py_with_scenarios(build_py):
    def run(self):
        super().run()
        source = Path(__file__).resolve().parent / "scenarios"
        target = Path(self.build_lib) / "hemo_fmu" / "scenarios"
        for pattern in SCENARIO_FILES:
            for f in source.glob(pattern):
                if f.is_file():
                    dest = target / f.relative_to(source)
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(f, dest)


setup(cmdclass={"build_py": build_py_with_scenarios})
