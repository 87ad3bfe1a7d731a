"""The ``evobots`` command line. Each command group lives in ``evobots.commands.<name>``.

A command module defines ``register(subparsers)``, adding parsers whose ``func`` default is
the handler ``(args) -> int``. Handlers import heavy libraries (MuJoCo, matplotlib) inside
the function so that ``evobots presets`` stays instant. A :class:`UserError` anywhere
becomes one line on stderr and exit status 2, and so does an ``OSError`` that no check
foresaw (it names the file).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from importlib import import_module
from typing import NoReturn

from . import __version__
from .errors import Terminated, UserError

#: Command modules under evobots.commands, in help order.
COMMAND_MODULES = ("core", "viewing", "physics", "adapt", "robustness", "creatures",
                   "behaviour", "sweeps", "report")


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and exit status 2) like every other error."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="evobots",
        description="Breed robot behaviours, controllers and bodies with genetic algorithms.",
    )
    parser.add_argument("--version", action="version", version=f"evobots {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        import_module(f"evobots.commands.{name}").register(sub)
    return parser


def _terminate(signum: int, frame: object) -> None:
    raise Terminated


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # Only the main thread may set a handler (main() called from a thread keeps its own).
    installed = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if installed else None
    try:
        return int(args.func(args) or 0)
    except UserError as e:
        print(f"evobots: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt as e:
        # run/resume record their directory in args.active_run once it exists.
        where = getattr(args, "active_run", None) or "RUN_DIR"
        what = "terminated" if isinstance(e, Terminated) else "interrupted"
        print(f"evobots: {what}; `evobots resume {where}` continues the run",
              file=sys.stderr)
        return 143 if isinstance(e, Terminated) else 130
    except BrokenPipeError:
        # The reader went away (`evobots presets | head`): not an error of ours. Point stdout
        # at devnull so the interpreter's final flush does not raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as e:
        # The system refused a file no check foresaw (a full disk, a folder gone read-only).
        where = f"{e.filename}: " if e.filename else ""
        print(f"evobots: error: {where}{e.strerror or e}", file=sys.stderr)
        return 2
    finally:
        if installed:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


if __name__ == "__main__":
    sys.exit(main())
