"""The documentation site builds strictly (every link and anchor checked), its generated pages are current and
every Python block of its pages runs on its own."""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO

DOCS = REPO / "docs"
#: ```python blocks of the hand-written pages (the generated API and CLI pages hold none).
#: A block that plans the whole replacement (``run_replacement``: about 15 s) is marked slow.
BLOCKS = [
    pytest.param(
        page,
        k,
        code,
        id=f"{page.relative_to(DOCS)}-{k}",
        marks=[pytest.mark.slow] if "run_replacement(" in code else [],
    )
    for page in sorted(DOCS.rglob("*.md"))
    for k, code in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), re.S))
]


def _gen_docs():
    spec = importlib.util.spec_from_file_location("gen_docs", REPO / "scripts" / "gen_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_generated_pages_are_current():
    """The CLI reference, the API pages, the module map and the generated blocks match today's code."""
    stale = [str(p.relative_to(REPO)) for p in _gen_docs().stale(slow=False)]
    assert stale == [], f"stale: {stale}; run `python scripts/gen_docs.py`"


@pytest.mark.slow
def test_generated_run_blocks_are_current():
    """The blocks that need a run of the library (the default budget's table and decision) match it."""
    stale = [str(p.relative_to(REPO)) for p in _gen_docs().stale(slow=True)]
    assert stale == [], f"stale: {stale}; run `python scripts/gen_docs.py`"


def test_cli_reference_has_every_subcommand():
    from bushing_pin.cli import build_parser

    page = (DOCS / "cli.md").read_text(encoding="utf-8")
    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    missing = [name for name in sub.choices if f"## `bushing-pin {name}`" not in page]
    assert missing == [] and "## `bushing-pin calibrate scanner fit`" in page, missing


def test_measured_blocks_are_filled():
    """The blocks that hold a run's output or timings (moved here from the README) are not empty."""
    update = importlib.util.spec_from_file_location("update_readme", REPO / "scripts" / "update_readme.py")
    script = importlib.util.module_from_spec(update)
    update.loader.exec_module(script)
    pages = {
        "demo-output": DOCS / "getting-started.md",
        "demo-time": DOCS / "getting-started.md",
        "bench-startup": DOCS / "performance.md",
    }
    for name, page in pages.items():
        body = script.block(page.read_text(encoding="utf-8"), name)
        assert body.strip() and "?" not in body, name


def test_every_page_is_in_the_navigation():
    nav = (REPO / "mkdocs.yml").read_text(encoding="utf-8")
    pages = [str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md")]
    assert [p for p in pages if p not in nav] == []


@pytest.mark.slow
def test_mkdocs_build_is_strict_clean(tmp_path):
    """``mkdocs build --strict``: a broken link, a missing anchor or a docstring griffe cannot parse fails."""
    mkdocs = shutil.which("mkdocs", path=str(Path(sys.executable).parent)) or shutil.which("mkdocs")
    if mkdocs is None:
        pytest.fail("mkdocs is not installed: it is in the locked venv (the docs extra)")
    proc = subprocess.run(
        [mkdocs, "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=REPO,
        capture_output=True,
        text=True,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
        check=False,
    )
    warnings = [line for line in proc.stderr.splitlines() if line.startswith(("WARNING", "ERROR"))]
    assert proc.returncode == 0, "\n".join(warnings) or proc.stderr[-3000:]
    assert (tmp_path / "site" / "api" / "ik" / "index.html").is_file()
    html = (tmp_path / "site" / "api" / "ik" / "index.html").read_text(encoding="utf-8")
    assert "solve_batch" in html, "mkdocstrings rendered no member of bushing_pin.ik"


@pytest.mark.parametrize(("page", "k", "code"), BLOCKS)
def test_python_block_runs(page, k, code, tmp_path, monkeypatch):
    """Each block defines every name it uses: it runs alone, in a fresh namespace, in an empty folder."""
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__docs__"}
    try:
        exec(compile(code, f"{page.relative_to(REPO)} python block {k}", "exec"), namespace)
    except Exception as exc:  # pragma: no cover - the message is the point
        pytest.fail(f"{page.relative_to(REPO)} python block {k} fails: {type(exc).__name__}: {exc}")
