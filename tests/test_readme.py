"""The README (README.new.md once swapped in) is true to today's code: its CLI table names every command and
its links resolve. Its former derived blocks live in docs/ now (limits: docs/limits.md; demo-output,
demo-time: docs/getting-started.md; bench-startup: docs/performance.md) and tests/test_site.py checks
them, as it runs the Python blocks that moved into the guides."""

from __future__ import annotations

import re

from tests.conftest import REPO

README = (REPO / "README.md").read_text(encoding="utf-8")


def test_cli_table_names_every_command():
    from bushing_pin.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    table = README[README.index("## CLI") :]
    for name, child in sub.choices.items():
        assert f"`bushing-pin {name}" in table, f"the CLI table misses `bushing-pin {name}`"
        for action in child._actions:
            if action.__class__.__name__ == "_SubParsersAction":
                for inner in action.choices:
                    assert re.search(rf"{name} [a-z /]*\b{inner}\b", README), f"README misses `{name} {inner}`"


def test_readme_is_short_and_its_links_resolve():
    assert len(README.splitlines()) <= 300
    targets = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", README)
    missing = [t for t in targets if not t.startswith("http") and not (REPO / t).exists()]
    assert missing == [], missing


def test_every_job_links_its_guide():
    for guide in ("urdf", "calibrate", "hand-eye", "fit-scan", "replacement", "budget"):
        assert f"(docs/guides/{guide}.md)" in README, guide
