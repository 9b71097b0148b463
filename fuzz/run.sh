#!/usr/bin/env bash
# Runs every fuzz target concurrently at the lowest CPU priority for SECONDS (default 1800),
# each under a 1 GB RSS limit, logging to fuzz/logs/<target>.log; crashes land in
# fuzz/artifacts/<target>/. Usage: fuzz/run.sh [SECONDS]. Build first:
#   cargo +nightly fuzz build -s none     (from the repository root; -s none: Rust code needs no ASan)
# then seed the corpora: fuzz/seed.sh.
set -euo pipefail
cd "$(dirname "$0")"
SECS="${1:-1800}"
mkdir -p logs
TARGETS="pickle npy npz ply obj calib_json openpose image_decode"
for t in $TARGETS; do
  mkdir -p "corpus/$t" "artifacts/$t"
  dict=()
  [ -f "$t.dict" ] && dict=(-dict="$t.dict")
  nice -n 19 "target/x86_64-unknown-linux-gnu/release/$t" "corpus/$t" "${dict[@]}" \
    -artifact_prefix="artifacts/$t/" -max_total_time="$SECS" -rss_limit_mb=1024 \
    -malloc_limit_mb=1024 -timeout=10 -max_len=65536 -print_final_stats=1 \
    > "logs/$t.log" 2>&1 &
done
wait
for t in $TARGETS; do
  echo "== $t"; grep -E "stat::number_of_executed_units|stat::peak_rss_mb|Done|SUMMARY|crash-|oom-|timeout-" "logs/$t.log" | tail -5
done
