#!/usr/bin/env bash
# Installs sogm with its test dependencies and runs every check, in the order CI runs them:
# Rust formatting, lints, tests and docs (without Python), the extension's lints, the
# doc-example check, Python lints and formatting, the stub check against the compiled
# module, mypy, and pytest.
set -euo pipefail
cd "$(dirname "$0")/.."

# Each step's header says how long the checks have run so far (to see where CI's time goes).
start=$SECONDS
step() { printf '\n==> [%dm%02ds] %s\n' $(((SECONDS - start) / 60)) $(((SECONDS - start) % 60)) "$*"; }

step "install sogm and its test dependencies (release build of the extension)"
python -m pip install --quiet --disable-pip-version-check ".[test]"

step "cargo fmt --check"
cargo fmt --all --check
step "cargo clippy (workspace default members, the core without and with its optional features, then the bindings)"
cargo clippy --all-targets -- -D warnings
cargo clippy -p sogm-core --no-default-features --all-targets -- -D warnings
cargo clippy -p sogm-core --features rayon --all-targets -- -D warnings
cargo clippy -p sogm-py --all-targets -- -D warnings
step "cargo test"
cargo test
step "cargo doc (warnings are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps -p sogm-core -p sogm-sim
step "every public Rust item has an # Example doc test"
python scripts/check_doc_examples.py
step "ruff check / ruff format --check"
ruff check .
ruff format --check .
step "stub check against the compiled module"
python -m mypy.stubtest sogm._core
step "mypy --strict on the package and on a file that uses the public API"
python -m mypy python/sogm tests/typing_public_api.py
step "pytest"
python -m pytest
step "done"
