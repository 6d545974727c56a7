"""Command-line interface: ``beamavc COMMAND [options]``.

This package is the only place that parses arguments, prints or writes
files. Each command lives in its own module with ``register(subparsers)``
and ``run(args) -> int``; heavy imports (numpy, scipy, matplotlib) happen
inside ``run`` so that ``beamavc --help`` stays fast.

User mistakes (a bad value, an existing output) print one line
``beamavc: error: ...`` on stderr and exit with code 2, without a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys

from .. import __version__

#: command name -> module (in the order shown by --help)
COMMANDS = {
    "modes": "modes",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse's own convention)
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (also used to generate the CLI reference)."""
    parser = _Parser(prog="beamavc",
                     description="Active vibration control of a cantilever beam: "
                                 "modal analysis, transfer functions, feedback control and "
                                 "time simulation (lumped-parameter model of the paper).")
    parser.add_argument("--version", action="version", version=f"beamavc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, module in COMMANDS.items():
        importlib.import_module(f".{module}", __name__).register(sub)
    return parser


def _raise_keyboard_interrupt(signum, frame):  # SIGTERM -> same clean-up as Ctrl-C
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``beamavc`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    except ValueError:  # not in the main thread (e.g. called from a test thread)
        pass
    try:
        return int(args.run(args) or 0)
    except ValueError as exc:  # user mistakes: validation errors carry a one-line message
        print(f"beamavc {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"beamavc {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `beamavc modes | head`
        return 0
