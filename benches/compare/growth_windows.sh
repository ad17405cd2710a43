#!/usr/bin/env bash
# Wall seconds per 5 ms window of the paper-settings GP1 growth (fixed dt 1e-8, T = 8 ms, gravity,
# the paper's box), this engine against LAMMPS's shared deck grown from the same seeds: ours
# from its checkpoints (one per 5 ms simulated, their times taken as they are written), LAMMPS's
# from its loop times (the deck runs in chunks of 1e-4 s). The LAMMPS side is the run that
# `benches/compare/time_to_packing.sh` makes (OUT/lammps.log, OUT/seeds.data); run that first
# (PART=lammps), or alongside on the other core.
#   bash benches/compare/growth_windows.sh      (OUT default out/time_to_packing, CORE default 0)
# Prints one row per window: simulated span, LAMMPS s, ours s, ours' speed over LAMMPS's.
# About as long as our paper-settings run (~40-60 min on one core).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${OUT:-out/time_to_packing}
core=${CORE:-0}
[ -f "$out/seeds.data" ] && [ -f "$out/lammps.log" ] || {
  echo "no LAMMPS run in $out: run PART=lammps bash benches/compare/time_to_packing.sh first" >&2
  exit 2
}
cargo build --release -q -p dem-cli
dem=$PWD/target/release/dem
r="$out/windows.h5"
rm -f "$r" "$r.partial" "$r.checkpoint"
# The paper case grown from LAMMPS's seeds: its particles are the state file's.
case_file="$out/hertz_gp1_from_seeds.toml"
sed -e '/^count *=/d' -e '/^diameter *=/d' \
    -e "s|^\[particles\]|[particles]\ninitial_state = \"$PWD/$out/seeds.data\"|" cases/paper/hertz_gp1.toml > "$case_file"
start=$(date +%s.%N)
taskset -c "$core" "$dem" run "$case_file" -o "$r" --threads 1 --quiet --set protocol.adaptive_step=false \
  --set output.checkpoint_interval=0.005 --set output.snapshot_interval=1.0 > "$out/windows.log" &
pid=$!
# Each checkpoint's wall time since the start: the k-th holds k x 0.005 s simulated (each is
# written aside and renamed in, so every new modification time is one new checkpoint).
python3 - "$r.checkpoint" "$start" "$pid" > "$out/windows_ours.txt" <<'EOF'
import os, sys, time
path, start, pid = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
seen, k = None, 0
def alive():
    try:
        os.kill(pid, 0)
        return True
    except OSError:
        return False
while alive():
    try:
        m = os.stat(path).st_mtime
    except FileNotFoundError:
        m = None
    if m is not None and m != seen:
        seen, k = m, k + 1
        print(f"{0.005 * k:.4f} {m - start:.1f}", flush=True)
    time.sleep(1.0)
EOF
wait $pid
end=$(awk '/done in/ {print $4; exit}' "$out/windows.log")
simend=$(awk '/done in/ {print $9; exit}' "$out/windows.log")
echo "$simend $end" >> "$out/windows_ours.txt"
printf "%-14s %10s %10s %8s\n" window_ms lammps_s ours_s speed
awk 'FNR == NR { if ($1 ~ /^[0-9.e+-]+$/) { t[++n] = $1; w[n] = $2 } next }
     /^Loop time/ { k++; lt[k] = $4 }
     END {
       prev_t = 0; prev_w = 0
       for (i = 1; i <= n; i++) {
         lo = int(prev_t / 1e-4 + 0.5); hi = int(t[i] / 1e-4 + 0.5); l = 0
         for (c = lo + 1; c <= hi; c++) l += lt[c]
         ours = w[i] - prev_w
         if (hi > lo) printf "%5.1f-%-8.1f %10.1f %10.1f %8.2f\n", prev_t * 1e3, t[i] * 1e3, l, ours, l / ours
         prev_t = t[i]; prev_w = w[i]
       }
     }' "$out/windows_ours.txt" "$out/lammps.log"
