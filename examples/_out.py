"""The output folder of an example: the one given on the command line, else a temporary one."""

from __future__ import annotations

import contextlib
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def output_folder(argv: list[str] | None = None) -> Iterator[Path]:
    """``argv[1]`` (created if missing; its parent must exist), or a temporary folder removed afterwards."""
    args = sys.argv[1:] if argv is None else argv
    if args:
        out = Path(args[0]).resolve()
        out.mkdir(exist_ok=True)
        yield out
        return
    with tempfile.TemporaryDirectory(prefix="bushing-pin-example-") as tmp:
        yield Path(tmp)
