#!/usr/bin/env bash
# The whole test suite, as CI runs it (.ci/run calls this). Needs only Rust (cargo) and
# Python 3 with pip: the bundled HDF5 is built by cargo, the Python module into .venv.
set -euo pipefail
cd "$(dirname "$0")/.."
# Style and lints first: they take seconds and fail fast. rustup adds the two components
# where the toolchain came without them.
if command -v rustup >/dev/null; then
    rustup component list --installed 2>/dev/null | grep -q '^rustfmt' || rustup component add rustfmt
    rustup component list --installed 2>/dev/null | grep -q '^clippy' || rustup component add clippy
fi
cargo fmt --all --check
cargo clippy --release --workspace --all-targets -q -- -D warnings
# Rust: engine core, CLI, physics and protocol tests, in release: the physics tests integrate
# millions of steps, and the release artifacts (with the bundled HDF5) serve the CLI and the
# Python wheel below. This run also builds the CLI the Python tests compare with
# (target/release/dem).
cargo test --release --workspace --exclude dem-py
# Python (dask for the sweeps, meshio (with h5py for XDMF), ase and vtk as independent readers
# of the exports):
# the module `dem` built (release, PEP 517 via maturin) into .venv, then its tests.
# Cargo's target dir is shared with the tests' release build above, and crates/feature-union
# gives both builds the same dependency features: the wheel compiles only pyo3, numpy and the
# module on top of the tests' dem-core; reruns only re-link the extension (seconds). maturin
# is installed into .venv and the wheel built without build isolation, so reruns need no
# download.
target="${CARGO_TARGET_DIR:-$PWD/target}"
case "$target" in /*) ;; *) target="$PWD/$target" ;; esac
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check "maturin>=1.16,<2" pytest scipy \
    "dask[distributed]" meshio h5py ase vtk
PATH="$PWD/.venv/bin:$PATH" CARGO_TARGET_DIR="$target" \
    .venv/bin/python -m pip install -q --disable-pip-version-check --no-build-isolation "./crates/dem-py[plot]"
DEM_CLI="$target/release/dem" .venv/bin/python -m pytest -q -W error python/tests
