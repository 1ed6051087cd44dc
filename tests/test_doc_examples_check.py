"""The check that every public Rust item has an `# Example` doc test finds what it should."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "check_doc_examples.py"


def _checker() -> ModuleType:
    spec = importlib.util.spec_from_file_location("check_doc_examples", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_an_item_without_an_example_is_reported_and_one_with_an_example_is_not() -> None:
    source = """
/// Documented, with an example.
///
/// # Example
/// ```
/// assert_eq!(1 + 1, 2);
/// ```
#[inline]
pub fn with_example() {}

/// Documented, but no example.
pub struct WithoutExample;

pub(crate) fn private_to_the_crate() {}

/// An example further up does not count for the next item.
pub enum AlsoWithout { A }
"""
    lines = source.splitlines()
    line_of = {
        name: lines.index(f"pub {name}") + 1
        for name in ("struct WithoutExample;", "enum AlsoWithout { A }")
    }
    assert _checker().missing_examples(source) == [
        (line_of["struct WithoutExample;"], "struct", "WithoutExample"),
        (line_of["enum AlsoWithout { A }"], "enum", "AlsoWithout"),
    ]


def test_every_public_item_of_the_robot_crates_has_an_example() -> None:
    r = subprocess.run([sys.executable, str(SCRIPT)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout
    assert "public items" in r.stdout
