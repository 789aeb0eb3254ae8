"""README.md and fmus/README.md say what the code does: every command they show runs as typed,
every Python block runs as printed, the command table is the parser's (issue 25, item 5).

What counts as a command of the docs (the rule):

* every line of every fenced ```bash block (a trailing `# comment` is not part of it);
* every inline code span whose first word is a program (PROGRAMS: `hemo-fmu`, `fmpy`,
  `python`, `pip`, `cc`, `apt`, ..., or a path into `.venv/bin/`), written out on one line;
* a `a && b` is two commands, each classified on its own.

A span holding a placeholder (an upper-case word such as NAME, DIR, FMU, or `...`, `<`, `[`,
`|`) is a synopsis, not a command: its options are checked against the parser instead
(test_options_the_docs_give_exist). A bare command name in prose (`hemo-fmu run`) is listed in
NAMES. A command that cannot run here is listed in EXEMPT with the reason. Every other one
runs, as typed, with bash, in a fresh copy of the checkout (its git-tracked files, with
`.venv` a link to the environment running the tests, the user cache the session's own), after
the commands SETUP names for it; it must exit with 0 (or RC) and leave the files FILES says
it writes.

Each ```python block runs in a fresh process in a fresh copy of the checkout, as printed.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = ("README.md", "fmus/README.md")
PROGRAMS = ("hemo-fmu", "fmpy", "python", "python3", "py", "pip", "cc", "chmod", "ecos", "dask", "apt",
            "xcode-select")
PLACEHOLDER = re.compile(r"\.\.\.|<|\[|\||\b[A-Z](?:[A-Z0-9_]*[A-Z])?\b")

# bare command names in prose: what they name is run elsewhere in full
NAMES = {"hemo-fmu run", "hemo-fmu cosim", "hemo-fmu build", "hemo-fmu doctor", "fmpy validate",
         "pip install", "hemo-fmu", "python3", "ecos", ".venv/bin/"}

EXEMPT = {
    "python3 -m venv .venv": "makes the reader's venv; tests/test_fresh_install.py makes one and "
                             "pip-installs the checkout into it (the next commands run in the test's)",
    ".venv/bin/pip install .": "pip install; tests/test_fresh_install.py does it in a new venv",
    '.venv/bin/pip install ".[test]"': "pip install (needs the package index)",
    ".venv/bin/python -m pytest -q": "the test suite itself, which holds this test",
    '.venv/bin/python -m pytest -q -m "not slow"': "the test suite itself, which holds this test",
    "pip install -e .": "pip install (rebuilds the core in the reader's environment)",
    "pip install .": "pip install",
    "pip install numpy scipy": "pip install (needs the package index)",
    "python3 -m pip install fmpy numpy scipy": "pip install (needs the package index)",
    "apt install gcc": "a system package manager, needs root",
    "apt install wine64 gcc-mingw-w64-x86-64": "a system package manager, needs root",
    "xcode-select --install": "macOS, a GUI installer",
    "py -m venv .venv": "Windows",
    "python -m ziglang cc -target x86_64-macos / aarch64-macos": "two compiler targets in one "
        "phrase, not a command; native/build_binaries.py runs them (tests/test_build_core.py)",
    "dask scheduler": "starts a Dask scheduler that runs until killed",
    "dask worker ADDRESS": "needs a Dask scheduler's address",
    "python benchmarks/fmu_step_overhead.py": "a timing benchmark: run by hand, never by a test",
    "python tools/valgrind_fmu_binary.py": "valgrind over four probe FMUs, many minutes; "
                                           "tests/test_native_fmu_crashes.py checks the same binary",
    "python tools/count_exit_aborts.py --runs 200": "200 fmpy processes under strict heap checks, "
                                                    "minutes; tests/test_native_fmu_crashes.py runs fewer",
    "chmod +x $(python3 -c \"import importlib.util as u; print(u.find_spec('ecospy')"
    ".submodule_search_locations[0])\")/binaries/ecos": "changes the installed ecospy wheel "
                                                          "(not a dependency; Ecos needs pip's tbb)",
}

BUILD_ALL = "hemo-fmu build --all"
FIVE_FMUS = [f"fmus/{n}.fmu" for n in ("heart", "windkessel", "venous_return",
                                         "fmu_aortic_bifurcation", "fmu_circle_of_willis")]
CHECKOUT_IBIF = "hemo-fmu cosim scenarios/heart_aortic_bifurcation.ssd --out results/ibif_checkout"
HEART_SOURCES = ("python -c \"import zipfile; zipfile.ZipFile('fmus/heart.fmu').extractall('heart_fmu')\"")
CC = "cc -std=c11 -O2 -shared -fPIC -fvisibility=hidden fmi/hemo_fmu.c -lm -lpthread"

SETUP = {
    "hemo-fmu run my_cca/cca.toml --out results/mine": ["hemo-fmu scenarios --copy cca my_cca"],
    "hemo-fmu cosim my_sys/heart_aortic_bifurcation.ssd --out results/my_sys":
        ["hemo-fmu scenarios --copy heart_aortic_bifurcation my_sys"],
    CHECKOUT_IBIF: [BUILD_ALL],
    "hemo-fmu ssp --all": [BUILD_ALL],
    "fmpy info fmus/fmu_aortic_bifurcation.fmu": [BUILD_ALL],
    "python -c \"import fmpy; fmpy.dump('fmus/heart.fmu', causalities=['parameter', 'input', "
    "'output'])\"": [BUILD_ALL],
    "fmpy simulate fmus_py/heart.fmu --stop-time 0.8 --output-interval 1e-3 --output-file heart.csv":
        ["hemo-fmu build --all --python -o fmus_py"],
    CC: [BUILD_ALL, HEART_SOURCES],
}
CWD = {CC: "heart_fmu/sources"}  # "in `sources/`" of an FMU

FILES = {
    ".venv/bin/hemo-fmu run cca --out results/cca --plot":
        [f"results/cca/{f}" for f in ("probes.csv", "summary.json", "probes.png", "space_time.png")],
    "hemo-fmu run cca --out results/cca": ["results/cca/probes.csv", "results/cca/summary.json"],
    "hemo-fmu run sherwin55 --out results/s55": ["results/s55/probes.csv"],
    "hemo-fmu run boileau2015_cca --out results/cca_openbf": ["results/cca_openbf/probes.csv"],
    "hemo-fmu run scenarios/data/boileau2015_cca/cca.yaml --out results/cca_openbf":
        ["results/cca_openbf/probes.csv"],
    "hemo-fmu run my_cca/cca.toml --out results/mine": ["results/mine/probes.csv"],
    "hemo-fmu scenarios --copy cca my_cca": ["my_cca/cca.toml", "my_cca/data/boileau2015_cca/cca_inlet.dat"],
    "hemo-fmu scenarios --copy heart_aortic_bifurcation my_sys":
        ["my_sys/heart_aortic_bifurcation.ssd"] + [f"my_sys/fmus/{n}.fmu" for n in
                                                     ("heart", "windkessel", "fmu_aortic_bifurcation")],
    "hemo-fmu cosim heart_aortic_bifurcation --out results/ibif":
        ["results/ibif/results.csv", "results/ibif/summary.json"],
    "hemo-fmu cosim heart_aortic_bifurcation --out results/cosim_ibif --plot":
        [f"results/cosim_ibif/{f}" for f in ("results.csv", "summary.json", "results.png", "probes.png")],
    "hemo-fmu cosim my_sys/heart_aortic_bifurcation.ssd --out results/my_sys": ["results/my_sys/results.csv"],
    CHECKOUT_IBIF: ["results/ibif_checkout/results.csv"],
    "hemo-fmu study study_heart_ibif --out results/s": ["results/s/samples.csv", "results/s/waveforms.npz"],
    "hemo-fmu study study_cca --out results/study_cca --plot":
        [f"results/study_cca/{f}" for f in ("samples.csv", "waveforms.npz", "hist_mid.png")],
    BUILD_ALL: FIVE_FMUS,
    "hemo-fmu build --all --fmi 3 -o fmus3": [f.replace("fmus/", "fmus3/") for f in FIVE_FMUS],
    "hemo-fmu build --all --python -o fmus_py": [f.replace("fmus/", "fmus_py/") for f in FIVE_FMUS],
    "hemo-fmu build scenarios/fmu_aortic_bifurcation.toml -o fmus/my_tree.fmu": ["fmus/my_tree.fmu"],
    "hemo-fmu ssp --all": [f"scenarios/{n}.ssd" for n in ("heart_aortic_bifurcation", "heart_circle_of_willis",
                                                          "closed_loop")]
                          + [f"fmus/{n}.ssp" for n in ("heart_aortic_bifurcation", "heart_circle_of_willis",
                                                       "closed_loop")],
    "fmpy simulate fmus_py/heart.fmu --stop-time 0.8 --output-interval 1e-3 --output-file heart.csv": ["heart.csv"],
    CC: ["heart_fmu/sources/a.out"],
}
# seconds each: a Dask cluster, a network, every system, pythonfmu FMUs, a C compile
SLOW = {"hemo-fmu study study_heart_ibif --out results/s",
        "hemo-fmu study study_cca --out results/study_cca --plot",
        "hemo-fmu run sherwin55 --out results/s55", "hemo-fmu ssp --all",
        "hemo-fmu build --all --python -o fmus_py",
        "fmpy simulate fmus_py/heart.fmu --stop-time 0.8 --output-interval 1e-3 --output-file heart.csv", CC}


# --- reading the docs -------------------------------------------------------------------

def _text(doc):
    return (REPO / doc).read_text(encoding="utf-8")


def fences(doc):
    """[(language, body)] of the fenced blocks."""
    return [(m.group(1), m.group(2)) for m in
            re.finditer(r"^```(\w*)\n(.*?)^```", _text(doc), re.S | re.M)]


def _without_fences(text):
    return re.sub(r"^```.*?^```", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S | re.M)


def _spans(doc):
    return [" ".join(m.group(1).split()) for m in re.finditer(r"`([^`]+)`", _without_fences(_text(doc)))]


def _is_program(s):
    first = s.split()[0]
    return first in PROGRAMS or first.startswith(".venv/bin/")


def bash_lines(doc):
    lines = []
    for lang, body in fences(doc):
        if lang == "bash":
            body = body.replace("\\\n", " ")
            lines += [re.sub(r"\s+#\s.*$", "", line).strip() for line in body.splitlines()]
    return [line for line in lines if line]


def candidates():
    """Every command of the docs (the rule above), in doc order, without repeats."""
    found = []
    for doc in DOCS:
        for s in bash_lines(doc) + [s for s in _spans(doc) if _is_program(s)]:
            for part in s.split(" && "):
                if part not in found:
                    found.append(part.strip())
    return found


def is_synopsis(cmd):
    if cmd in EXEMPT:
        return False
    return bool(PLACEHOLDER.search(cmd.split('"')[0] if cmd.startswith("python -c") else cmd))


def runnable():
    return [c for c in candidates() if c not in NAMES and c not in EXEMPT and not is_synopsis(c)]


# --- running ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    """The files a clone holds (tracked, and new ones not ignored), copied once."""
    dest = tmp_path_factory.mktemp("checkout") / "hemo-fmu"
    names = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
                           cwd=REPO, capture_output=True, check=True).stdout.decode().split("\0")
    for name in filter(None, names):
        if (REPO / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(REPO / name, dest / name)
    return dest


@pytest.fixture
def checkout(pristine, tmp_path):
    """A fresh copy of the checkout, `.venv` being the environment that runs the tests."""
    here = tmp_path / "hemo-fmu"
    shutil.copytree(pristine, here)
    (here / ".venv").symlink_to(sys.prefix, target_is_directory=True)
    return here


def _env():
    env = dict(os.environ)
    env.pop("HEMO_FMU_ROOT", None)
    env["PATH"] = str(Path(sys.prefix) / "bin") + os.pathsep + env.get("PATH", "")
    env["MPLBACKEND"] = "Agg"
    return env  # HEMO_FMU_CACHE: the session's (tests/conftest.py)


def _bash(cmd, cwd, timeout=600):
    return subprocess.run(["bash", "-c", cmd], cwd=cwd, env=_env(), capture_output=True, text=True,
                          timeout=timeout)


def _params(commands):
    return [pytest.param(c, id=c[:70], marks=[pytest.mark.slow] if c in SLOW else []) for c in commands]


@pytest.mark.parametrize("cmd", _params(runnable()))
def test_doc_command_runs_as_typed(cmd, checkout):
    for step in SETUP.get(cmd, []):
        done = _bash(step, checkout)
        assert done.returncode == 0, f"setup {step!r}: {done.stderr[-2000:]}"
    done = _bash(cmd, checkout / CWD.get(cmd, "."))
    assert done.returncode == 0, f"{cmd!r} exited {done.returncode}:\n{done.stdout[-1500:]}\n{done.stderr[-3000:]}"
    missing = [f for f in FILES.get(cmd, []) if not (checkout / f).is_file()]
    assert not missing, f"{cmd!r} did not write {missing}"


def test_build_all_writes_exactly_the_five_fmus(checkout):
    assert _bash(BUILD_ALL, checkout).returncode == 0
    assert sorted(p.name for p in (checkout / "fmus").glob("*.fmu")) == sorted(Path(f).name for f in FIVE_FMUS)


def test_the_rule_finds_the_docs_commands():
    """The extraction finds what the docs show (a broken rule would run nothing), and every
    exemption and name still appears in them (no stale entries)."""
    found = candidates()
    assert ".venv/bin/hemo-fmu run cca --out results/cca --plot" in found
    assert "hemo-fmu study study_cca --out results/study_cca --plot" in found
    assert BUILD_ALL in found and CC in found
    assert len(runnable()) >= 20
    stale = [c for c in list(EXEMPT) + list(SETUP) + list(FILES) + sorted(NAMES) + sorted(SLOW)
             if c not in found]
    assert not stale, f"listed in this test but no longer in the docs: {stale}"


def test_no_command_hides_in_an_indented_block():
    """Commands are fenced (```bash), so the rule above sees them."""
    for doc in DOCS:
        lines = _without_fences(_text(doc)).splitlines()
        for k, line in enumerate(lines):
            if line.startswith("    ") and (k == 0 or not lines[k - 1].strip()):
                word = line.split()[0]
                assert word not in PROGRAMS and not word.startswith((".venv", "from", "import")), \
                    f"{doc}:{k + 1}: an indented code block; fence it: {line.strip()}"


# --- Python blocks ----------------------------------------------------------------------

def python_blocks():
    return [(doc, k, body) for doc in DOCS
            for k, body in enumerate(b for lang, b in fences(doc) if lang == "python")]


PY_FILES = {("README.md", 1): ["results/study_cca/samples.csv"],
            ("fmus/README.md", 0): ["my_fmus/heart.fmu", "my_fmus/my_ibif_tree.fmu",
                                    "my_fmus/heart_stiff.fmu", "my_fmus/wk_stiff.fmu"]}
PY_SLOW = {("README.md", 1)}  # a Dask cluster of two workers


@pytest.mark.parametrize("doc,k,body", [
    pytest.param(d, k, b, id=f"{d}-{k}", marks=[pytest.mark.slow] if (d, k) in PY_SLOW else [])
    for d, k, b in python_blocks()])
def test_python_block_runs_as_printed(doc, k, body, checkout):
    (checkout / "doc_block.py").write_text(body)
    done = subprocess.run([sys.executable, "doc_block.py"], cwd=checkout, env=_env(),
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{doc} python block {k}:\n{body}\n{done.stderr[-3000:]}"
    assert "Traceback" not in done.stderr
    missing = [f for f in PY_FILES.get((doc, k), []) if not (checkout / f).is_file()]
    assert not missing, f"{doc} python block {k} did not write {missing}"


def test_python_blocks_found():
    assert sorted((d, k) for d, k, _ in python_blocks()) == [("README.md", 0), ("README.md", 1),
                                                             ("fmus/README.md", 0)]


def test_a_block_that_starts_a_local_cluster_has_the_main_guard():
    """Dask's LocalCluster starts processes that import the script: without the guard each
    starts the study again ("Nanny failed to start")."""
    for doc, k, body in python_blocks():
        if "run_study(" in body:
            assert re.search(r'^if __name__ == "__main__":\n(    .*\n|\n)*    .*run_study\(', body, re.M), \
                f"{doc} python block {k} calls run_study outside an `if __name__ == \"__main__\":` guard"


# --- options and counts -----------------------------------------------------------------

def _cli_table():
    sys.path.insert(0, str(REPO / "tools"))
    try:
        import cli_table
    finally:
        sys.path.pop(0)
    return cli_table


def test_readme_command_table_is_the_parsers():
    """README.md holds exactly what `python tools/cli_table.py` prints (every option of every
    subcommand, in its first column)."""
    tool = _cli_table()
    text = _text("README.md")
    assert tool.current(text) == tool.table(text), "run python tools/cli_table.py --write"
    assert "TODO" not in tool.current(text)


def _doc_invocations():
    """Every hemo-fmu command line the docs show, commands and synopses: inline spans, lines of
    any fenced block (a synopsis's indented continuation lines joined to it)."""
    out = []
    for doc in DOCS:
        out += [s for s in _spans(doc) if s.startswith("hemo-fmu ")]
        for _, body in fences(doc):
            for chunk in re.split(r"\n(?!\s)", body):
                chunk = " ".join(re.sub(r"\s+#\s.*$", "", chunk, flags=re.M).split())
                if chunk.startswith(("hemo-fmu ", ".venv/bin/hemo-fmu ")):
                    out.append(chunk.removeprefix(".venv/bin/"))
    return out


def test_options_the_docs_give_exist():
    """No option in the docs is unknown to the parser of the command it is given to."""
    tool = _cli_table()
    subs = tool.subparsers()
    wrong = []
    for line in _doc_invocations():
        words = line.split()
        if words[1] in ("--help", "--version", "COMMAND"):  # COMMAND: any of them
            continue
        sub = subs.get(words[1])
        if sub is None:
            wrong.append(f"{line}: no command {words[1]!r}")
            continue
        known = tool.options(sub) | {"-h", "--help"}
        for opt in re.findall(r"(?<![\w./'-])(--?[a-z][a-z0-9-]*)", " ".join(words[2:])):
            if opt not in known:
                wrong.append(f"{line}: {opt}")
    assert not wrong, "options the parser does not know:\n" + "\n".join(wrong)


def test_every_option_is_in_the_readme():
    """Each option (by one of its names, -o or --output) is in a `hemo-fmu COMMAND ...` span."""
    import argparse
    tool = _cli_table()
    text = _text("README.md")
    missing = [f"{name} {'/'.join(a.option_strings)}" for name, sub in tool.subparsers().items()
               for a in sub._actions if a.option_strings and not isinstance(a, argparse._HelpAction)
               and not any(re.search(rf"`hemo-fmu {name} [^`]*(?<![\w-]){re.escape(o)}(?![\w-])", text)
                           for o in a.option_strings)]
    assert not missing, f"options README.md does not give: {missing}"


COUNT = re.compile(r"\b\d[\d,]*\s+(?:slow\s+|fast\s+)?tests?\b", re.I)
SUBSET = re.compile(r"\b\d[\d,]*\s+of\s+\d[\d,]*\b")


def _claims_a_count(line):
    return bool(COUNT.search(line) or (SUBSET.search(line) and re.search(r"\btests?\b|not slow", line)))


def test_the_count_rule_sees_a_count():
    assert _claims_a_count("runs everything: about 900 tests, about 4 to 5 minutes")
    assert _claims_a_count('the `-m "not slow"` subset (463 of 505)')
    assert not _claims_a_count("without them those two tests say so and skip")


def test_no_readme_line_claims_a_test_count():
    """Counts of tests rot with every test added: the docs say how to count them instead."""
    claims = [f"{doc}: {line.strip()}" for doc in DOCS for line in _text(doc).splitlines()
              if _claims_a_count(line)]
    assert not claims, "\n".join(claims)
