"""The README's command table ("What is in the box"), its first column generated from the
command line's parser (``hemo_fmu.cli.commands.build_parser``), so the table cannot drift
from ``hemo-fmu COMMAND --help``.

    python tools/cli_table.py            # print the table (the README's descriptions kept)
    python tools/cli_table.py --write    # put it into README.md
    python tools/cli_table.py --check    # exit 1 if README.md does not hold it

Each row is ``| `SYNOPSIS` | DESCRIPTION |``: the synopsis lists every positional argument and
every option of the subcommand, as argparse knows them (metavars as ``--help`` shows them;
required options without brackets, mutually exclusive ones joined by ``|``); the description
is the README's own text for that command (a new command gets a placeholder row to fill in).
tests/test_docs_run.py checks that README.md holds exactly what this prints.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
HEADER = "| command | what it does |\n|---|---|\n"


def _metavar(action) -> str:
    if isinstance(action.metavar, tuple):
        return " ".join(action.metavar)
    if action.metavar:
        return action.metavar
    if action.choices:
        return "{" + ",".join(str(c) for c in action.choices) + "}"
    return action.dest.upper()


def _option(action) -> str:
    flag = max(action.option_strings, key=len) if len(action.option_strings) > 1 else action.option_strings[0]
    short = [s for s in action.option_strings if not s.startswith("--")]
    flag = short[0] if short else flag  # -o (as the docs write it), else the long name
    return flag if action.nargs == 0 else f"{flag} {_metavar(action)}"


def _build_parser():
    """hemo-fmu's parser: the installed package's, else (a bare checkout) the source tree's,
    without leaving the source tree on sys.path (a process this runs in may start others,
    which inherit sys.path and would import an uninstalled copy)."""
    try:
        from hemo_fmu.cli.commands import build_parser
    except ImportError:
        src = str(REPO / "src")
        sys.path.insert(0, src)
        try:
            from hemo_fmu.cli.commands import build_parser
        finally:
            sys.path.remove(src)
    return build_parser()


def subparsers(parser=None) -> dict[str, argparse.ArgumentParser]:
    """{command name: its parser}, in the order the parser defines them."""
    if parser is None:
        parser = _build_parser()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    raise RuntimeError("the parser has no subcommands")


def options(sub: argparse.ArgumentParser) -> set[str]:
    """Every option string of a subcommand (-h/--help left out)."""
    return {s for a in sub._actions if not isinstance(a, argparse._HelpAction) for s in a.option_strings}


def synopsis(name: str, sub: argparse.ArgumentParser) -> str:
    groups = {id(a): g for g in sub._mutually_exclusive_groups for a in g._group_actions}
    parts, done = [], set()
    for action in sub._actions:
        if isinstance(action, argparse._HelpAction) or id(action) in done:
            continue
        if not action.option_strings:
            meta = _metavar(action)
            parts.append(f"[{meta}]" if action.nargs == "?" else meta)
            continue
        group = groups.get(id(action))
        if group is not None:
            members = group._group_actions
            done.update(id(a) for a in members)
            text = " | ".join(_option(a) for a in members)
            parts.append(f"({text})" if group.required else f"[{text}]")
            continue
        parts.append(_option(action) if action.required else f"[{_option(action)}]")
    return " ".join(["hemo-fmu", name, *parts])


def _cell(text: str) -> str:
    return "`" + text.replace("|", "\\|") + "`"


def readme_rows(text: str) -> dict[str, str]:
    """{command: description} of the command table in README text."""
    start = text.index(HEADER)
    rows = {}
    for line in text[start + len(HEADER):].splitlines():
        if not line.startswith("| `hemo-fmu "):
            break
        m = re.match(r"\| `hemo-fmu ([a-z-]+)[^`]*` \| (.*) \|$", line)
        if m:
            rows[m.group(1)] = m.group(2)
    return rows


def table(text: str | None = None) -> str:
    text = README.read_text() if text is None else text
    descriptions = readme_rows(text)
    lines = [f"| {_cell(synopsis(n, p))} | {descriptions.get(n, 'TODO: say what it does')} |"
             for n, p in subparsers().items()]
    return HEADER + "\n".join(lines) + "\n"


def current(text: str) -> str:
    """The table as README text holds it now."""
    start = text.index(HEADER)
    end = start + len(HEADER)
    for line in text[end:].splitlines(keepends=True):
        if not line.startswith("| "):
            break
        end += len(line)
    return text[start:end]


def main(argv=None) -> int:
    args = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    args.add_argument("--write", action="store_true", help="replace the table in README.md")
    args.add_argument("--check", action="store_true", help="exit 1 if README.md's table differs")
    ns = args.parse_args(argv)
    text = README.read_text()
    new = table(text)
    if ns.write:
        README.write_text(text.replace(current(text), new))
    elif ns.check:
        if current(text) != new:
            print("README.md's command table differs from the parser's: run python tools/cli_table.py --write",
                  file=sys.stderr)
            return 1
    else:
        sys.stdout.write(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
