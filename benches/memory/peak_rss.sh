#!/usr/bin/env bash
# Peak resident memory of `dem run` per particle of a dense bed, beside the estimate that
# `dem check` refuses a case by (crates/dem-core/src/case/memory.rs): the anchors' dense GP1
# packing (5000 particles) tiled to N particles, held for a few steps (Hertz-Mindlin, paper
# material, no gravity: the tiles stay at rest), then analysed and written, on one thread:
# once with a checkpoint written mid-run (what the estimate covers: Ctrl-C writes one too),
# once without.
#   bash benches/memory/peak_rss.sh [N ...]        (default 200000 1000000; ~2 min)
set -euo pipefail
cd "$(dirname "$0")/../.."
dem=${DEM:-target/release/dem}
# The anchor: $ANCHOR, else where the benchmarks look (src/bench_states.rs).
anchor=${ANCHOR:-}
for a in ../shared/anchors/data/dense_gp1.data shared/anchors/data/dense_gp1.data; do
    [ -n "$anchor" ] || { [ -f "$a" ] && anchor=$a; } || true
done
[ -n "$anchor" ] || { echo "no dense_gp1.data: set ANCHOR=/path/to/dense_gp1.data" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
[ $# -gt 0 ] || set -- 200000 1000000
printf '%10s %14s %14s %16s %14s %14s\n' particles "peak MiB" "B/particle" "no-ckpt B/part" "estimate MiB" "est B/particle"
for n in "$@"; do
    # Tiles of the anchor box (5000 particles each), as near a cube of tiles as N allows.
    python3 - "$anchor" "$n" "$work/state.csv" "$work/box" <<'PY'
import sys
src, n, csv, box = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
lines = open(src).read().split("\n")
lo, hi = [0.0] * 3, [0.0] * 3
for l in lines:
    for k, (a, b) in enumerate((("xlo", "xhi"), ("ylo", "yhi"), ("zlo", "zhi"))):
        if l.endswith(f"{a} {b}"):
            lo[k], hi[k] = map(float, l.split()[:2])
atoms = lines.index("Atoms") + 2
ps = [list(map(float, l.split()[2:])) for l in lines[atoms:] if l.strip()]
parts = [(d / 2, x, y, z) for d, _rho, x, y, z in ps]
tiles = -(-n // len(parts))
c = [1, 1, 1]
while c[0] * c[1] * c[2] < tiles:
    c[c.index(min(c))] += 1
# The period along each axis: the box plus what particles reach beyond its walls.
below = [max(0.0, max(p[0] - (p[k + 1] - lo[k]) for p in parts)) for k in range(3)]
above = [max(0.0, max(p[0] - (hi[k] - p[k + 1]) for p in parts)) for k in range(3)]
period = [hi[k] - lo[k] + below[k] + above[k] for k in range(3)]
out, count = open(csv, "w"), 0
for cz in range(c[2]):
    for cy in range(c[1]):
        for cx in range(c[0]):
            for r, x, y, z in parts:
                if count == n:
                    break
                out.write(f"{x + cx * period[0]!r},{y + cy * period[1]!r},{z + cz * period[2]!r},{r!r}\n")
                count += 1
out.close()
open(box, "w").write(" ".join(repr(lo[k] + c[k] * period[k]) for k in range(3)) + "\n")
PY
    read -r bx by bz < "$work/box"
    cat > "$work/case.toml" <<TOML
name = "peak_rss"
[material]
density = 2500.0
youngs_modulus = 6.3e9
poisson_ratio = 0.24
restitution = 0.95
friction = 0.1
[particles]
initial_state = "state.csv"
max_initial_overlap = 0.1   # the anchor holds overlaps up to 7.3% of the radius
[container]
size = [$bx, $by, $bz]
[contact]
law = "hertz"
[effects]
gravity = false
[time]
step = 1e-8
[neighbor]
skin = 2.5e-6
[protocol]
kind = "run"
t_end = 6e-8
[output]
checkpoint_interval = 3e-8
TOML
    est=$("$dem" check "$work/case.toml" --json | python3 -c 'import json, sys; print(json.load(sys.stdin)["memory_bytes"])')
    grep -v checkpoint_interval "$work/case.toml" > "$work/nockpt.toml"
    peak() {
        /usr/bin/time -v "$dem" run "$1" -o "$work/out.h5" --threads 1 --quiet > /dev/null 2> "$work/time"
        rm -f "$work"/out.*
        awk -F': ' '/Maximum resident set size/ {print $2}' "$work/time"
    }
    kib=$(peak "$work/case.toml")
    nockpt=$(peak "$work/nockpt.toml")
    awk -v n="$n" -v kib="$kib" -v no="$nockpt" -v est="$est" 'BEGIN {
        printf "%10d %14.0f %14.0f %16.0f %14.0f %14.0f\n", n, kib / 1024, kib * 1024 / n, no * 1024 / n, est / 1048576, est / n }'
done
