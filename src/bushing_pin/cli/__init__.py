"""Command-line interface: ``bushing-pin SUBCOMMAND ...``.

Each subcommand lives in its own module of this package and exposes
``register(subparsers)``; modules are discovered automatically, so adding a
subcommand touches no shared file. Domain errors (:class:`BushingPinError`)
become one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence

from bushing_pin import __version__
from bushing_pin.errors import BushingPinError

EPILOG = """examples:
  bushing-pin urdf --check
  bushing-pin urdf -o /tmp/arm.urdf --set h5=1.65 --set boom_translation.upper=2.4
  bushing-pin fk 0 0.5 0.2 0 0.3 1.0 0.2
  bushing-pin ik --position 0.8789 1.4630 2.6679 --direction 0.1045 0.8781 0.4669 --fix hook_telescope=0.5
  bushing-pin info
  bushing-pin scan --noise 0.2mm --out cloud.ply
  bushing-pin calibrate simulate --poses 50 -o campaign.csv --held-out held_out.csv
  bushing-pin load --ratio 2:1
  bushing-pin demo --out report/
"""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every discovered subcommand."""
    parser = _Parser(
        prog="bushing-pin",
        description="Kinematics, calibration, scanning, load and workflow tools for the "
        "UHV valve-side bushing replacement manipulator. SI units (m, rad, N) unless an "
        "option says otherwise.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"bushing-pin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    _plain_text(parser)
    return parser


def _plain_text(parser: argparse.ArgumentParser) -> None:
    """Drop reST markup (````code````) from the help texts that come from module docstrings."""
    for attr in ("description", "epilog"):
        text = getattr(parser, attr)
        if text:
            setattr(parser, attr, text.replace("``", ""))
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                _plain_text(child)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``bushing-pin`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BushingPinError as exc:
        print(f"bushing-pin {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bushing-pin: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`bushing-pin scan --table1 | head`): not our error.
        # Point stdout at devnull so that the interpreter's final flush stays quiet.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
