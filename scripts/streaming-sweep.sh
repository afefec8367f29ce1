#!/usr/bin/env bash
# The two streaming schemes side by side with `conduit bench`: for each grid x operator x
# thread count, REPS rounds alternating two-lattice and in-place, medians (and the values) in
# MLUPS, printed as markdown rows. What `lbm_core::stream::IN_PLACE_FROM_BYTES` is chosen from
# (docs/performance.md, "Streaming: two lattices or in place").
#
# Environment (lists are comma-separated; grids separated by ';'): GRIDS ("--n 64;--n 96;--n 128;
# --n 256;--nx 1000 --ny 50"), OPS (bgk,kbc), THREADS (1,2), REPS (3), TAU (0.5555555555555556),
# CONDUIT (a built `conduit` binary to use instead of building one).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
grids=${GRIDS:---n 64;--n 96;--n 128;--n 256;--nx 1000 --ny 50}
ops=${OPS:-bgk,kbc}
threads_list=${THREADS:-1,2}
reps=${REPS:-3}
tau=${TAU:-0.5555555555555556}
if [ -n "${CONDUIT:-}" ]; then
    conduit=$CONDUIT
else
    cargo build --release -q -p conduit-app
    conduit="$root/target/release/conduit"
fi
mlups() { python3 -c 'import json,sys; print(round(json.loads(sys.stdin.readlines()[-1])["mlups"], 1))'; }
median() { sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}'; }
echo "| grid | operator | threads | two-lattice | in-place | in-place / two-lattice |"
echo "|---|---|---|---|---|---|"
IFS=';' read -r -a grid_list <<< "$grids"
for grid in "${grid_list[@]}"; do
    for op in ${ops//,/ }; do
        for t in ${threads_list//,/ }; do
            two=() inp=()
            for _ in $(seq "$reps"); do
                # shellcheck disable=SC2086
                two+=("$("$conduit" --threads "$t" --json bench $grid --operator "$op" --tau "$tau" --streaming two-lattice | mlups)")
                # shellcheck disable=SC2086
                inp+=("$("$conduit" --threads "$t" --json bench $grid --operator "$op" --tau "$tau" --streaming in-place | mlups)")
            done
            m2=$(printf '%s\n' "${two[@]}" | median)
            mi=$(printf '%s\n' "${inp[@]}" | median)
            ratio=$(python3 -c "print(round($mi / $m2, 2))")
            echo "| ${grid} | $op | $t | $m2 (${two[*]}) | $mi (${inp[*]}) | $ratio |"
        done
    done
done
