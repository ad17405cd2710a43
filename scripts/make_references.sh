#!/usr/bin/env bash
# Makes the reference packings that `dem fingerprint` compares against: full runs of a paper
# case at the paper's settings (dt 1e-8 s fixed, T = 8 ms, xi = 0.01), one per seed, one
# core each. Usage: bash scripts/make_references.sh CASE SEED... (e.g. cases/paper/hertz_gp1.toml 1 2 3)
# A quick case (cases/quick/X.toml) goes to references/quick/X. KEEP_STEP=1 keeps the case's
# own growth step (adaptive_step; JKR seeds need it: at the fixed step their snap-in is unstable). Results go to out/reference/NAME/seedN.h5 (each
# ~40-120 min on one core), then into references/NAME/ with their final states only.
set -euo pipefail
cd "$(dirname "$0")/.."
case="$1"; shift
name="$(basename "$case" .toml)"
# cases/quick/X.toml -> references/quick/X (the quick studies' references)
case "$case" in */quick/*) name="quick/$name" ;; esac
dem="${DEM:-target/release/dem}"
mkdir -p "out/reference/$name"
for seed in "$@"; do
    out="out/reference/$name/seed$seed.h5"
    cp="$out.checkpoint"
    [ -f "$cp" ] || [ ! -f "$out.checkpoint.json" ] || cp="$out.checkpoint.json" # version 1
    if [ -f "$out" ]; then
        echo "$out exists"
    elif [ -f "$cp" ]; then
        "$dem" run --resume "$cp" --threads 1 --quiet
    else
        step=(--set protocol.adaptive_step=false)
        [ "${KEEP_STEP:-0}" = 1 ] && step=()
        "$dem" run "$case" -o "$out" --threads 1 --quiet \
            --set seed="$seed" "${step[@]}" --set output.snapshot_interval=0.005
    fi
    mkdir -p "references/$name"
    "$dem" export "$out" -o "references/$name/seed$seed.h5"
done
