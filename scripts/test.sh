#!/usr/bin/env bash
# The test command: installs what the build needs, runs every Rust test,
# then builds and installs the Python package (python/) into a virtual
# environment and runs its tests, then the MPI tests (OpenMPI installed,
# the binary built with the feature `mpi`, reports on 1-4 ranks).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh --test
cargo test --workspace

# The Python package, installed as `pip install ./python` installs it, in
# cargo's dev profile: it shares the crates the tests above compiled, so
# only pyo3 and the bindings are built. pip, maturin and the test
# dependencies come from PyPI (pip's cache keeps them between runs).
target="${CARGO_TARGET_DIR:-target}"
venv="$target/python-venv"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q pytest numpy pandas polars pyarrow
MATURIN_PEP517_ARGS="--profile dev --strip" "$venv/bin/python" -m pip install -q ./python
DISCDIAG_BIN="$target/debug/discdiag" "$venv/bin/python" -m pytest -q python/tests

# MPI: only the report crate and the binary are built again with the
# feature (the rest of the build is shared); mpirun runs the ranks as root
# in containers (--allow-run-as-root) and more ranks than cores
# (--oversubscribe), see tests/mpi.rs.
bash scripts/deps.sh --mpi
cargo test --features mpi --test mpi
