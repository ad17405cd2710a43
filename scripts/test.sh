#!/usr/bin/env bash
# The whole test suite, as CI runs it (.ci/run calls this). Needs only Rust (cargo) and
# Python 3 with pip: the bundled HDF5 is built by cargo, the Python module into .venv.
set -euo pipefail
cd "$(dirname "$0")/.."
# Rust: engine core, CLI, physics and protocol tests (the test profile is optimised).
cargo test --workspace --exclude dem-py
