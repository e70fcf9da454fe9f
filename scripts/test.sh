#!/usr/bin/env bash
# The test command: installs what the build needs, then runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh --test
cargo test --workspace
