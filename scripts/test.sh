#!/usr/bin/env bash
# Run every test of lunar_cat on a fresh machine.
#
# Sets up what the tests need (a Rust toolchain if none is found, and a Python
# virtual environment in .venv with the packages of py/requirements-test.txt),
# then runs the formatters/linters, the Rust tests and the Python tests.
set -euo pipefail
cd "$(dirname "$0")/.."

source scripts/lib.sh
ensure_rust
ensure_venv py/requirements-test.txt

# The Python package, built from py/ (release build of the Rust extension; pip always
# rebuilds a local folder, so the tests see the current source). The README's install line.
step "pip install ./py"
.venv/bin/python -m pip install --quiet ./py

# The Rust tests that compare against MuJoCo run this interpreter.
export LUNAR_CAT_PYTHON="$PWD/.venv/bin/python"

step "generated assets are up to date"
python3 assets/generate_urdf.py --check

step "cargo fmt"
cargo fmt --all -- --check

step "cargo clippy"
cargo clippy --workspace --all-targets -- -D warnings

step "cargo test"
cargo test --workspace

step "ruff"
.venv/bin/ruff check .
.venv/bin/ruff format --check .

step "pytest"
.venv/bin/python -m pytest -q tests/python

step "all tests passed"
