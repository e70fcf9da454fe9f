#!/usr/bin/env bash
# Installs the system packages the build needs when they are missing:
# libhdf5 (found through pkg-config by hdf5-metno). Debian/Ubuntu only;
# elsewhere it says what to install.
set -euo pipefail
if pkg-config --exists hdf5 2>/dev/null; then
  exit 0
fi
if command -v apt-get >/dev/null 2>&1; then
  echo "discdiag: installing libhdf5-dev and pkg-config (needed by the HDF5 readers)" >&2
  SUDO=""
  if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libhdf5-dev pkg-config >/dev/null
else
  echo "discdiag: please install the HDF5 C library (1.10 or newer) with pkg-config metadata" >&2
  exit 1
fi
