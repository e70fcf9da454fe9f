#!/usr/bin/env bash
# Installs the system packages the build needs when they are missing:
# libhdf5 (found through pkg-config by hdf5-metno) and Python 3 with venv
# (pyo3 in python/ asks the interpreter for its configuration; the tests
# build the Python package in a virtual environment); with --test also
# Debian's chromium, in which the tests load the report's index.html; with
# --mpi OpenMPI and libclang (the feature `mpi`: rsmpi finds MPI through
# mpicc and generates its bindings with bindgen) and mpirun for the tests.
# Debian/Ubuntu only; elsewhere it says what to install.
set -euo pipefail
want=()
pkg-config --exists hdf5 2>/dev/null || want+=(libhdf5-dev pkg-config)
python3 -c 'import ensurepip, venv' 2>/dev/null || want+=(python3 python3-venv)
for arg in "$@"; do
  case "$arg" in
    --test) command -v chromium >/dev/null 2>&1 || want+=(chromium) ;;
    --mpi)
      { command -v mpicc && command -v mpirun; } >/dev/null 2>&1 || want+=(libopenmpi-dev openmpi-bin)
      # libclang itself (libclang.so* or libclang-N.so*), not libclang-cpp,
      # which other packages bring and bindgen cannot load.
      clang=no
      for f in /usr/lib/llvm-*/lib/libclang.so* /usr/lib/llvm-*/lib/libclang-[0-9]*.so* \
        /usr/lib/*-linux-gnu/libclang-[0-9]*.so*; do
        [ -e "$f" ] && clang=yes
      done
      [ "$clang" = yes ] || want+=(libclang-dev)
      ;;
    *) echo "deps.sh: unknown option $arg (expected --test or --mpi)" >&2; exit 2 ;;
  esac
done
[ ${#want[@]} -eq 0 ] && exit 0
if command -v apt-get >/dev/null 2>&1; then
  echo "discdiag: installing ${want[*]}" >&2
  SUDO=""
  if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${want[@]}" >/dev/null
else
  echo "discdiag: please install ${want[*]} (the HDF5 C library 1.10 or newer with pkg-config metadata; Python 3.9 or newer with venv; chromium for the tests; an MPI library with mpicc and mpirun, and libclang, for the feature mpi)" >&2
  exit 1
fi
