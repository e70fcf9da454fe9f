#!/usr/bin/env bash
# The main job on the embedded default, in out/:
#  1. simulate the paper's reference disc (Sect. 2.2) at N = 20 000 for one
#     orbit at R = 1 (about half a minute on 2 cores);
#  2. measure it: Sigma(R) with the vertical profile (Fig. 2), the <v_R> map
#     (Fig. 3) and the alpha_2D fit (App. B, Fig. 8);
#  3. describe and convert the bundled real Phantom dump of the same disc.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cargo build --release --quiet
bin=target/release/discdiag
out=out
mkdir -p "$out"
"$bin" simulate --scene disc --n 20000 --tmax 6.283185307179586 --dt-out 1.5707963267948966 -o "$out/disc"
last=$(ls "$out"/disc/snap_*.h5 | tail -n 1)
"$bin" info "$last"
"$bin" sigma "$last" --log -o "$out/sigma.csv" --plot "$out/sigma.png"
"$bin" vr-map "$last" -o "$out/vr_map.csv" --plot "$out/vr_map.png"
"$bin" fit-alpha "$last" --R 1 --R 2 -o "$out/fit_alpha.json" --plot "$out/fit_alpha.png"
"$bin" info fixtures/phantom/disc20k_00000
for ext in h5 parquet arrow; do
  "$bin" convert fixtures/phantom/disc20k_00000 -o "$out/disc20k_00000.$ext"
done
echo "wrote the run in $out/disc/ (snapshots, timeseries.csv, run.json) and tables and figures in $out/" >&2
