#!/usr/bin/env bash
# Seed corpora for the fuzz targets, made from simulator output (nothing committed):
# a tiny `behave synth` capture (2 Kinects, lens distortion, JPEG masks) and the files
# `behave body export` writes. Usage: fuzz/seed.sh [path/to/behave]  (default: target/release/behave)
set -euo pipefail
export BEHAVE_NO_PROGRESS=1
cd "$(dirname "$0")"
BEHAVE="${1:-../target/release/behave}"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
"$BEHAVE" --threads 1 synth --out "$TMP/cap" --sequences 2 --frames 1 --resolution 96x72 \
  --kinects 0,1 --distortion --seed 7 >/dev/null
"$BEHAVE" --threads 1 body export --out "$TMP/body.npz" >/dev/null 2>&1 || true
for t in pickle npy npz ply obj calib_json openpose image_decode; do mkdir -p "corpus/$t"; done
n=0
cp_to() { # cp_to TARGET FILE...
  local t="$1"; shift
  for f in "$@"; do n=$((n + 1)); cp "$f" "corpus/$t/seed_$n$(basename "$f" | tr ' ' _ | sed 's/.*\(\.[a-z]*\)$/\1/')"; done
}
find "$TMP" -name '*.pkl' -print0 | while IFS= read -r -d '' f; do cp_to pickle "$f"; done
find "$TMP" -name '*.npy' -print0 | while IFS= read -r -d '' f; do cp_to npy "$f"; done
find "$TMP" -name '*.npz' -size -200k -print0 | while IFS= read -r -d '' f; do cp_to npz "$f"; done
find "$TMP" -name '*.ply' -size -200k -print0 | while IFS= read -r -d '' f; do cp_to ply "$f"; done
find "$TMP" -name '*.obj' -size -200k -print0 | while IFS= read -r -d '' f; do cp_to obj "$f"; done
find "$TMP" \( -name calibration.json -o -name config.json \) -print0 | while IFS= read -r -d '' f; do cp_to calib_json "$f"; done
find "$TMP" -name 'k*.color.json' -print0 | while IFS= read -r -d '' f; do cp_to openpose "$f"; done
find "$TMP" \( -name '*.png' -o -name '*.jpg' \) -size -100k -print0 | while IFS= read -r -d '' f; do cp_to image_decode "$f"; done
for t in corpus/*; do echo "$t: $(ls "$t" | wc -l) files"; done
