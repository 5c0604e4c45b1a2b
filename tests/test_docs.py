"""Documents that must stay true to the code: the README's module map, the tests the errata link to, the
benchmark tables (copied from ``benchmarks/results/``)."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys

from tests.conftest import REPO

TEST_REF = re.compile(r"`(tests/[\w/]+\.py)::(\w+)`")


def test_readme_module_map_is_generated_from_the_layout():
    proc = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "module_map.py"), "--check"], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr


def test_every_linked_test_exists():
    """docs/errata.md (and the README) name tests as ``tests/x.py::test_y``: each must exist."""
    refs = []
    for doc in (REPO / "docs" / "errata.md", REPO / "README.md"):
        refs += TEST_REF.findall(doc.read_text(encoding="utf-8"))
    assert len(refs) >= 10
    missing = [f"{f}::{name}" for f, name in refs if f"def {name}(" not in (REPO / f).read_text(encoding="utf-8")]
    assert missing == [], missing


def _update_readme():
    spec = importlib.util.spec_from_file_location("update_readme", REPO / "scripts" / "update_readme.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_bench_block_is_its_results_file():
    """Each ``bench-NAME`` block of the docs holds ``benchmarks/results/bench_NAME.md`` as it is (a table
    typed by hand, or a file regenerated without ``update_readme.py --only bench``, fails), and every results
    file is shown somewhere; no benchmark is run."""
    script = _update_readme()
    assert "bench-startup" in script.bench_blocks() and len(script.bench_blocks()) >= 10
    found = script.bench_mismatches(script.documents())
    assert found == {"stale": [], "no file": [], "not shown": []}, (
        f"{found}; run `python scripts/update_readme.py --only bench`"
    )


def test_a_results_file_names_its_command_machine_runs_and_date():
    """The first line of every results file says how it was made (the docs show it above the table)."""
    header = re.compile(
        r"^`python -m benchmarks\.bench_\w+[^`]*` \([^;]*\d+ cores, Python [\d.]+, Pinocchio [\d.]+, NumPy [\d.]+"
        r"[^;]*; .*\d.*; \d{4}-\d\d-\d\d\):$"
    )
    for path in sorted((REPO / "benchmarks" / "results").glob("bench_*.md")):
        first = path.read_text(encoding="utf-8").splitlines()[0]
        assert header.match(first), (path.name, first)


def test_a_changed_figure_or_a_missing_file_is_found(tmp_path):
    """The comparison finds one changed digit, a block without a file and a file no page shows."""
    script = _update_readme()
    results = tmp_path / "results"
    results.mkdir()
    (results / "bench_x_y.md").write_text("`python -m benchmarks.bench_x` (...):\n\n| a |\n|---|\n| 1.5x |\n")
    body = script.bench_blocks(results)["bench-x-y"]
    page = tmp_path / "page.md"
    page.write_text(f"text\n<!-- BEGIN bench-x-y -->{body}<!-- END bench-x-y -->\n")
    assert script.bench_mismatches([page], results) == {"stale": [], "no file": [], "not shown": []}
    page.write_text(f"<!-- BEGIN bench-x-y -->{body.replace('1.5x', '1.6x')}<!-- END bench-x-y -->\n")
    assert script.bench_mismatches([page], results)["stale"] == ["bench-x-y"]
    page.write_text(f"<!-- BEGIN bench-z -->{body}<!-- END bench-z -->\n")
    assert script.bench_mismatches([page], results) == {"stale": [], "no file": ["bench-z"], "not shown": ["bench-x-y"]}
