"""The docs hold what they claim: docs/python.md runs as written (its
python blocks, in order, in one namespace, in a fresh directory), and
docs/baselines.md's tables are its committed report's."""

from __future__ import annotations

import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "python.md"
TABLES = ROOT / "tools" / "baselines_table.py"


def test_the_python_page_runs(tmp_path, monkeypatch) -> None:
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) >= 5
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(DOC), "exec"), namespace)
    assert (tmp_path / "m-gail-curve.png").stat().st_size > 0
    assert (tmp_path / "runs" / "pendulum-m-gail" / "progress.csv").exists()
    assert not (tmp_path / "data" / "bad.npz").exists()


def _check_tables(doc: pathlib.Path) -> subprocess.CompletedProcess:
    report = ROOT / "docs" / "baselines-report" / "report.md"
    return subprocess.run(
        [sys.executable, str(TABLES), "--check", str(report), str(doc)], capture_output=True, text=True
    )


def test_the_baselines_tables_are_the_reports() -> None:
    """docs/baselines.md's final-return and compute tables are the committed
    report's (tools/baselines_table.py lays them out)."""
    doc = ROOT / "docs" / "baselines.md"
    ok = _check_tables(doc)
    assert ok.returncode == 0, ok.stderr


def test_a_changed_baselines_table_is_caught(tmp_path) -> None:
    """One number changed in a copy of the doc fails the check, which
    leaves the copy as it was."""
    text = (ROOT / "docs" / "baselines.md").read_text()
    assert text.count("| 916.4 ▲ |") == 1
    changed = tmp_path / "baselines.md"
    changed.write_text(text.replace("| 916.4 ▲ |", "| 916.5 ▲ |"))
    bad = _check_tables(changed)
    assert bad.returncode == 1
    assert "its tables are not" in bad.stderr
    assert changed.read_text() != text  # --check wrote nothing
