#!/usr/bin/env bash
# Two builds of `examples/dense_steps` side by side in one run (this machine varies by ~8%
# from day to day, so figures of two commits compare only when measured together):
# dense Hertz / linear / JKR / frictionless on one thread, dense and dilute Hertz on one and
# two threads, each build in turn, two rounds.
#   bash benches/compare/steps.sh OLD_BINARY NEW_BINARY
# e.g. `git worktree add /tmp/old <commit> && (cd /tmp/old && cargo build --release --example
# dense_steps)`, then OLD_BINARY = /tmp/old/target/release/examples/dense_steps.
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 OLD_BINARY NEW_BINARY" >&2; exit 2; }
old=$1 new=$2
for b in "$old" "$new"; do [ -x "$b" ] || { echo "$b: not an executable" >&2; exit 2; }; done
specs=("1 3000 hertz dense_gp1" "2 3000 hertz dense_gp1" "1 20000 hertz dilute_ff" "2 20000 hertz dilute_ff"
       "1 3000 linear dense_gp1" "1 3000 jkr dense_gp1" "1 3000 frictionless dense_gp1")
for round in 1 2; do
    for which in old new; do
        b=$old; [ "$which" = new ] && b=$new
        for spec in "${specs[@]}"; do
            read -r threads steps law state <<<"$spec"
            rate=$(DEM_THREADS=$threads "$b" "$steps" "$law" "$state" | sed 's/.*s, \([0-9.e+]*\) particle-steps.*/\1/')
            printf '%s\t%s\t%s threads\t%s\t%s\t%s\n' "$round" "$which" "$threads" "$law" "$state" "$rate"
        done
    done
done
