"""docs/python.md runs as written: its python blocks, in order, in one
namespace, in a fresh directory."""

from __future__ import annotations

import pathlib
import re

DOC = pathlib.Path(__file__).resolve().parents[2] / "docs" / "python.md"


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
