#!/usr/bin/env bash
# Runs the lbmpy peer benchmark (../shared/peers) and `conduit bench` one after the other on the same
# machine, D2Q9, same size, precision, thread count and relaxation rate (omega = 1.8), and prints both
# medians and their ratio. Environment: N (1024), PREC (f64), THREADS (1), REPS (3), OPS (srt).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
peers=${PEERS:-$root/../shared/peers}
work=${WORK:-/tmp/lbm-peers}
n=${N:-1024}
prec=${PREC:-f64}
threads=${THREADS:-1}
reps=${REPS:-3}
ops=${OPS:-srt}

if [ ! -x "$work/.venv/bin/python" ]; then
    py=$(command -v python3.12 || ls /root/.pyenv/versions/3.12.*/bin/python3 2>/dev/null | head -1)
    [ -n "$py" ] || { echo "lbmpy 2.1.1 needs Python >= 3.12" >&2; exit 1; }
    rm -rf "$work" && cp -r "$peers" "$work" && chmod -R u+w "$work"
    "$py" -m venv "$work/.venv"
    "$work/.venv/bin/pip" install -q lbmpy==2.1.1 pystencils==2.1 py-cpuinfo
fi
cargo build --release -q -p conduit-app

echo "== lbmpy (${ops}, ${n}^2, ${prec}, ${threads} thread(s))"
(cd "$work" && .venv/bin/python lbmpy_bench.py --ops "$ops" --sizes "$n" --prec "$prec" \
    --threads "$threads" --reps "$reps" | tail -n +4)

for op in ${ops//,/ }; do
    case $op in srt) ours=bgk ;; trt) ours=trt ;; *) continue ;; esac
    runs=()
    for _ in $(seq "$reps"); do
        runs+=("$("$root/target/release/conduit" bench --n "$n" --precision "$prec" --threads "$threads" \
            --operator "$ours" --tau 0.5555555555555556 --json | tail -1 |
            python3 -c 'import json,sys; print(json.load(sys.stdin)["mlups"])')")
    done
    median=$(printf '%s\n' "${runs[@]}" | sort -g | sed -n "$(( (reps + 1) / 2 ))p")
    echo "== conduit bench ${ours}: median ${median} MLUPS (runs: ${runs[*]})"
done
