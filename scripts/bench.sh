#!/usr/bin/env bash
# Runs every Google Benchmark program in BIN_DIR and keeps the results in OUT_DIR (console text and
# JSON), plus the peer comparisons whose scripts are in bench/. Usage: scripts/bench.sh [BIN_DIR] [OUT_DIR]
set -euo pipefail
bin_dir=${1:-build/bin}
out_dir=${2:-out/bench}
mkdir -p "$out_dir"
shopt -s nullglob
for b in "$bin_dir"/*_bench; do
  name=$(basename "$b")
  echo "== $name"
  "$b" --benchmark_min_time=0.5 --benchmark_out="$out_dir/$name.json" --benchmark_out_format=json \
    | tee "$out_dir/$name.txt"
done
