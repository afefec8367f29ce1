#!/usr/bin/env bash
# The memory bandwidth one and two threads get here (scripts/bandwidth.c: an in-place update of
# 1 GiB, best of 5), alternating ROUNDS (3) times; prints "threads GB/s" per run and the median
# two-thread / one-thread ratio: the most a memory-bound kernel can scale by on this machine.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(mktemp -d)/bandwidth
gcc -O3 -march=native -fopenmp "$root/scripts/bandwidth.c" -o "$bin"
one=() two=()
for _ in $(seq "${ROUNDS:-3}"); do
    r1=$(OMP_NUM_THREADS=1 "$bin"); r2=$(OMP_NUM_THREADS=2 "$bin")
    echo "$r1"; echo "$r2"
    one+=("${r1#* }"); two+=("${r2#* }")
done
median() { sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}'; }
m1=$(printf '%s\n' "${one[@]}" | median); m2=$(printf '%s\n' "${two[@]}" | median)
python3 -c "import sys; a, b = map(float, sys.argv[1:]); print(f'median: 1 thread {a} GB/s, 2 threads {b} GB/s, ratio {b / a:.2f}')" "$m1" "$m2"
