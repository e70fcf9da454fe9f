#!/usr/bin/env bash
# The main job on the embedded default: `discdiag demo` simulates the
# paper's reference disc (Sect. 2.2) at N = 60 000 for three orbits at R = 1
# and runs every diagnostic of the paper on its snapshots (`report`), into
# out/demo/ (the run in out/demo/run, the report with index.html in
# out/demo/report); then it describes the bundled real Phantom dump.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cargo build --release --quiet
bin=target/release/discdiag
"$bin" demo -o out/demo "$@"
"$bin" info fixtures/phantom/disc20k_00000
