"""Generate the CLI reference (docs/cli.md) from ``beamavc.cli.build_parser()``.

The docs build calls :func:`render` (``docs/hooks.py``), so the reference
always matches the parser; ``python docs/gen_cli_reference.py`` writes
docs/cli.md by hand (e.g. to read it without building the site).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

PAGE = Path(__file__).with_name("cli.md")


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _help_of(parser: argparse.ArgumentParser, name: str) -> str:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                if choice.dest == name:
                    return choice.help or ""
    return ""


def _cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _option(action: argparse.Action) -> str:
    if not action.option_strings:
        return f"`{action.metavar or action.dest}`"
    flags = ", ".join(action.option_strings)
    if action.nargs == 0:
        return f"`{flags}`"
    metavar = action.metavar
    if metavar is None:
        metavar = "{" + ",".join(map(str, action.choices)) + "}" if action.choices \
            else action.dest.upper()
    if isinstance(metavar, tuple):
        metavar = " ".join(metavar)
    if action.nargs in ("+", "*"):
        metavar = f"{metavar} [...]"
    return f"`{flags} {metavar}`"


def _default(action: argparse.Action) -> str:
    if action.nargs == 0 or action.default in (None, argparse.SUPPRESS) \
            or action.default is False:
        return ""
    return f"`{action.default}`"


def _usage(parser: argparse.ArgumentParser) -> str:
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "96"  # the same wrapping on every machine
    try:
        return parser.format_usage().strip()
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


def render() -> str:
    from beamavc.cli import build_parser

    parser = build_parser()
    parser.prog = "beamavc"
    subs = _subparsers(parser)
    out = ["# CLI reference", "",
           "Generated from the argument parser (`beamavc.cli.build_parser()`) when the",
           "documentation is built. `beamavc COMMAND --help` prints the same.", "",
           "Common to every command:", "",
           "- `--config FILE` reads a [study file](guide/study-files.md); options given on",
           "  the command line override it.",
           "- Output files are checked before any computation: an existing file is kept",
           "  unless `--force` is given, and files are written atomically",
           "  ([outputs](guide/outputs.md)).",
           "- Exit codes: 0 success, 2 invalid input (one line `beamavc COMMAND: error: ...`",
           "  on stderr, no traceback), 130 interrupted (Ctrl-C or SIGTERM, no partial file).",
           "", "```text", _usage(parser), "```", "",
           "| command | purpose |", "| --- | --- |"]
    out += [f"| [`{name}`](#{name}) | {_cell(_help_of(parser, name))} |" for name in subs]
    for name, p in subs.items():
        out += ["", f"## {name}", ""]
        if p.description:
            out += [p.description, ""]
        out += ["```text", _usage(p), "```"]
        for group in p._action_groups:
            actions = [a for a in group._group_actions if not isinstance(a, argparse._HelpAction)]
            if not actions:
                continue
            title = group.title or "options"
            if title in ("optional arguments", "options"):
                title = "options"
            out += ["", f"**{title}**", "", "| option | default | description |",
                    "| --- | --- | --- |"]
            out += [f"| {_option(a)} | {_default(a)} | {_cell(a.help or '')} |"
                    for a in actions]
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    PAGE.write_text(render(), encoding="utf-8")
    print(f"wrote {PAGE}", file=sys.stderr)
