#!/usr/bin/env bash
# Time to a packing: LAMMPS's paper-settings GP1 run (../shared/anchors/lammps/in.gp1, dt 1e-8,
# T = 8 ms, to 40 ms simulated, past rest at ~38.8 ms) on one core, and on the other core, at the
# same time, the fast presets (cases/fast/*.toml), three seeds each; then every packing judged by
# `dem fingerprint` against the reference packings of references/ (the LAMMPS packing against
# hertz_gp1's too: the cross-check of the references with an independent code).
#   bash benches/compare/time_to_packing.sh [PRESET...]   (default: hertz_gp1 hertz_gp2)
# Environment: SEEDS (default "1 2 3"), LMP_STEPS (default 4000000), LMP_CORE / OUR_CORE (0 / 1),
# OUT (default out/time_to_packing), LMP_SEED (default 101: the seed of the placement LAMMPS
# grows from, written by our engine in the paper's 0.4745 mm box), PART (both | lammps | ours:
# run one side only, e.g. LAMMPS while the other core is still busy, then the presets, which
# also report a LAMMPS run already in OUT). Installs the Debian package lammps when lmp is
# missing and we are root. About an hour: LAMMPS's run is the long pole.
set -euo pipefail
cd "$(dirname "$0")/../.."
presets=("${@:-hertz_gp1 hertz_gp2}")
read -r -a presets <<< "${presets[*]}"
seeds=${SEEDS:-1 2 3}
lmp_steps=${LMP_STEPS:-4000000}
out=${OUT:-out/time_to_packing}
lmp_core=${LMP_CORE:-0}; our_core=${OUR_CORE:-$(( $(nproc) > 1 ? 1 : 0 ))}
if [ -d ../shared/anchors ]; then anchors=$(cd ../shared/anchors && pwd); else anchors=$(cd shared/anchors && pwd); fi
if ! command -v lmp >/dev/null && [ "$(id -u)" = 0 ]; then
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq lammps) >/dev/null || true
fi
cargo build --release -q -p dem-cli
dem=$PWD/target/release/dem
mkdir -p "$out"
out=$(cd "$out" && pwd)
part=${PART:-both}
# LAMMPS's seeds: our placement at xi = 0.01 in the paper's box (snapshot 0 of a run stopped at once).
[ "$part" = ours ] || "$dem" run cases/paper/hertz_gp1.toml -o "$out/seeds.h5" --quiet --threads 1 --set seed=${LMP_SEED:-101} \
  --set protocol.t_end=1e-8 --set output.snapshot_interval=1.0 --set protocol.adaptive_step=false >/dev/null
[ "$part" = ours ] || "$dem" export "$out/seeds.h5" --snapshot 0 -o "$out/seeds.data" >/dev/null
lmp_pid=
if [ "$part" = ours ]; then
  :
elif command -v lmp >/dev/null; then
  deck=$PWD/benches/compare/lammps/gp1_final.in
  ( cd "$anchors/lammps" && /usr/bin/time -f %e -o "$out/lammps.wall" taskset -c $lmp_core lmp -var data "$out/seeds.data" \
      -var nwin $lmp_steps -var dump "$out/lammps_gp1.dump" -in "$deck" -echo none -screen none -log "$out/lammps.log" ) &
  lmp_pid=$!
else
  echo "lmp not found: the LAMMPS side is skipped"
fi
if [ "$part" = lammps ]; then wait $lmp_pid; presets=(); fi
printf "%-12s %6s %10s %10s %9s\n" preset seed wall_s sim_ms steps > "$out/ours.txt"
for p in "${presets[@]}"; do
  for s in $seeds; do
    r="$out/${p}_s$s.h5"
    rm -f "$r" "$r.partial"
    /usr/bin/time -f %e -o "$out/${p}_s$s.wall" taskset -c $our_core "$dem" run cases/fast/$p.toml -o "$r" \
      --threads 1 --quiet --set seed=$s > "$out/${p}_s$s.log"
    awk -v p=$p -v s=$s -v w=$(cat "$out/${p}_s$s.wall") '/done in/ {printf "%-12s %6s %10.1f %10.3f %9s\n", p, s, w, $9*1e3, $7}' \
      "$out/${p}_s$s.log" >> "$out/ours.txt"
  done
done
[ -n "$lmp_pid" ] && wait $lmp_pid
echo "== our fast presets (core $our_core), wall seconds"; cat "$out/ours.txt"
if [ -f "$out/lammps.wall" ]; then
  # Wall seconds to 38.8 ms simulated (where our paper-settings runs come to rest): the loop
  # times of the deck's first 388 runs of 10000 steps (in.gp1 runs in chunks of nchunk steps).
  lw=$(awk '/^Loop time/ {n++; if (n <= 388) s += $4} END {printf "%.1f", s}' "$out/lammps.log")
  echo "== LAMMPS paper-settings GP1 (core $lmp_core): $(cat "$out/lammps.wall") s for $lmp_steps steps, ${lw} s to 38.8 ms"
  awk -v l="$lw" 'NR > 1 {printf "  %-12s seed %s: %.1f s = 1/%.1f of LAMMPS to 38.8 ms\n", $1, $2, $3, l/$3}' "$out/ours.txt"
fi
for p in "${presets[@]}"; do
  ref=references/${p%_soft*}
  [ -d "$ref" ] || { echo "no references in $ref"; continue; }
  echo "== $p (three seeds) against $ref"
  "$dem" fingerprint "$out/${p}"_s[0-9]*.h5 --reference "$ref" | sed -n '/^bounds/,$p'
done
if [ -f "$out/lammps_gp1.dump" ] && [ -d references/hertz_gp1 ]; then
  echo "== LAMMPS's paper-settings GP1 against references/hertz_gp1 (cross-check)"
  "$dem" fingerprint "$out/lammps_gp1.dump" --reference references/hertz_gp1 --material-from cases/paper/hertz_gp1.toml | sed -n '/^bounds/,$p'
fi
