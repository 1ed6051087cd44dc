"""Every public item of the Rust crates that go onto robots has an `# Example` doc test.

Rust has no stable lint for this (rustdoc's `missing_doc_code_examples` needs nightly), so
this script checks it: every `pub fn`, `pub struct`, `pub enum`, `pub trait` and
`pub type` in `crates/sogm-core/src` and `crates/sogm-sim/src` must have `# Example` in the
doc comment directly above it (attributes in between are fine). `pub(crate)` items, the
bindings crate and constants are not checked. The examples themselves run in
`cargo test`.

Run: python scripts/check_doc_examples.py (exit status 1 and a list when one is missing).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CRATES = ("sogm-core", "sogm-sim")
PUBLIC_ITEM = re.compile(r"\s*pub (?:const |unsafe )?(fn|struct|enum|trait|type) (\w+)")


def missing_examples(source: str) -> list[tuple[int, str, str]]:
    """The `(line, kind, name)` of every public item of `source` without `# Example`."""
    lines = source.splitlines()
    missing = []
    for i, line in enumerate(lines):
        match = PUBLIC_ITEM.match(line)
        if not match:
            continue
        k = i - 1
        doc = []
        while k >= 0 and lines[k].strip().startswith(("///", "#[")):
            doc.append(lines[k])
            k -= 1
        if not any("# Example" in d for d in doc if d.strip().startswith("///")):
            missing.append((i + 1, match.group(1), match.group(2)))
    return missing


def main() -> int:
    total = 0
    problems = []
    for crate in CRATES:
        for path in sorted((ROOT / "crates" / crate / "src").rglob("*.rs")):
            text = path.read_text(encoding="utf-8")
            total += sum(1 for line in text.splitlines() if PUBLIC_ITEM.match(line))
            for line, kind, name in missing_examples(text):
                problems.append(f"{path.relative_to(ROOT)}:{line}: pub {kind} {name}")
    if problems:
        print(f"{len(problems)} of {total} public items have no `# Example` doc test:")
        print("\n".join(problems))
        return 1
    print(f"all {total} public items of {', '.join(CRATES)} have an `# Example` doc test")
    return 0


if __name__ == "__main__":
    sys.exit(main())
