"""The README's Python example runs as written."""

from __future__ import annotations

import os
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(tmp_path: Path) -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README has a Python example"
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        namespace: dict[str, object] = {}
        exec(compile(blocks[0], str(README), "exec"), namespace)
    finally:
        os.chdir(cwd)
    assert (tmp_path / "map.npz").exists() and (tmp_path / "map.pgm").exists()
    window = namespace["window"]
    assert window.shape == (100, 100, 3)  # type: ignore[attr-defined]
