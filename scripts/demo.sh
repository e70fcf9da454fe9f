#!/usr/bin/env bash
# The main job on the embedded default: describe the bundled Phantom dump and
# convert it to every output format, in out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cargo build --release --quiet
bin=target/release/discdiag
mkdir -p out
"$bin" info fixtures/phantom/disc20k_00000
for ext in h5 parquet arrow; do
  "$bin" convert fixtures/phantom/disc20k_00000 -o "out/disc20k_00000.$ext"
done
"$bin" info --json out/disc20k_00000.h5 > out/disc20k_00000.info.json
echo "wrote out/disc20k_00000.{h5,parquet,arrow} and out/disc20k_00000.info.json" >&2
