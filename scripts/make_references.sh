#!/usr/bin/env bash
# Makes the reference packings that `dem fingerprint` compares against: full runs of a paper
# case at the paper's settings (dt 1e-8 s fixed, T = 8 ms, xi = 0.01), one per seed, one
# core each. Usage: bash scripts/make_references.sh CASE SEED... (e.g. cases/paper/hertz_gp1.toml 1 2 3)
# Results go to out/reference/NAME/seedN.h5 (each ~40-60 min on one core); then
# `dem fingerprint --extract` keeps their final states under references/.
set -euo pipefail
cd "$(dirname "$0")/.."
case="$1"; shift
name="$(basename "$case" .toml)"
dem="${DEM:-target/release/dem}"
mkdir -p "out/reference/$name"
for seed in "$@"; do
    out="out/reference/$name/seed$seed.h5"
    if [ -f "$out" ]; then echo "$out exists"; continue; fi
    cp="$out.checkpoint.json"
    if [ -f "$cp" ]; then
        "$dem" run --resume "$cp" --threads 1 --quiet
    else
        "$dem" run "$case" -o "$out" --threads 1 --quiet \
            --set seed="$seed" --set protocol.adaptive_step=false \
            --set output.snapshot_interval=0.005
    fi
done
