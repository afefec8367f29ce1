#!/usr/bin/env bash
# Side by side with lbmpy 2.1.1 (the code generator behind waLBerla), D2Q9 or D3Q19, omega = 1.8: for each
# configuration (operator x N x precision x threads) REPS rounds, each round one lbmpy repetition
# (scripts/lbmpy_bench.py: its full periodic step and its bare kernel, each timed for MIN_TIME s
# after waiting for a quiet machine; loadguard.py) and then one `conduit bench`, so that both see
# the same machine state; medians over the rounds. Prints a markdown table, and with
# TABLE=docs/performance.md replaces the table between its "compare-lbmpy" markers.
#
# Environment (lists are comma-separated): LATTICE (d2q9, or d3q19: an N^3 box; srt and trt only),
# OPS (srt; srt, trt, kbc), N (1024), PREC (f64),
# THREADS (1), REPS (3), STREAMING (auto: what `conduit bench` uses by default), STORAGE (unset:
# ours stores its populations in PREC, as lbmpy does; f32 or f16: `conduit bench --storage`), MIN_TIME (1),
# TARGET (auto: AVX-512 where the CPU has it, AVX2 otherwise), TABLE (unset: print only),
# CONDUIT (a built `conduit` binary to use instead of building one).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=${WORK:-/tmp/lbm-peers}
ops=${OPS:-srt}
sizes=${N:-1024}
precs=${PREC:-f64}
threads_list=${THREADS:-1}
reps=${REPS:-3}
streaming=${STREAMING:-auto}
min_time=${MIN_TIME:-1}
target=${TARGET:-auto}
lattice=${LATTICE:-d2q9}
storage=${STORAGE:-}
case $lattice in d2q9) power=2 ;; d3q19) power=3 ;; *) echo "LATTICE: $lattice is not d2q9 or d3q19" >&2; exit 2 ;; esac

if [ ! -x "$work/.venv/bin/python" ]; then
    py=$(command -v python3.12 || ls /root/.pyenv/versions/3.12.*/bin/python3 2>/dev/null | head -1)
    [ -n "$py" ] || { echo "lbmpy 2.1.1 needs Python >= 3.12" >&2; exit 1; }
    rm -rf "$work" && mkdir -p "$work"
    "$py" -m venv "$work/.venv"
    "$work/.venv/bin/pip" install -q lbmpy==2.1.1 pystencils==2.1 py-cpuinfo
fi
cp "$root/scripts/lbmpy_bench.py" "$root/scripts/loadguard.py" "$work/"
if [ -n "${CONDUIT:-}" ]; then
    conduit=$CONDUIT
else
    cargo build --release -q -p conduit-app
    conduit="$root/target/release/conduit"
fi

median() { sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}'; }

rows=()
for op in ${ops//,/ }; do
    case $op in srt) ours=bgk ;; trt) ours=trt ;; kbc) ours=kbc ;; *) echo "OPS: $op is not srt, trt or kbc" >&2; exit 2 ;; esac
    if [ "$lattice" = d3q19 ] && [ "$op" = kbc ]; then echo "OPS: kbc runs on d2q9 only" >&2; exit 2; fi
    for n in ${sizes//,/ }; do
        for prec in ${precs//,/ }; do
            for t in ${threads_list//,/ }; do
                step=() kernel=() mine=() used=""
                for _ in $(seq "$reps"); do
                    rm -f "$work/round.json"
                    (cd "$work" && .venv/bin/python lbmpy_bench.py --ops "$op" --sizes "$n" --prec "$prec" \
                        --threads "$t" --reps 1 --min-time "$min_time" --target "$target" --stencil "$lattice" \
                        --json "$work/round.json" > /dev/null)
                    step+=("$(python3 -c 'import json,sys; print(json.loads(open(sys.argv[1]).readline())["step_mlups"])' "$work/round.json")")
                    kernel+=("$(python3 -c 'import json,sys; print(json.loads(open(sys.argv[1]).readline())["kernel_mlups"])' "$work/round.json")")
                    line=$("$conduit" --threads "$t" --json bench --lattice "$lattice" --n "$n" --precision "$prec" \
                        --operator "$ours" --tau 0.5555555555555556 --streaming "$streaming" ${storage:+--storage "$storage"} | tail -1)
                    mine+=("$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["mlups"])' "$line")")
                    used=$(python3 -c 'import json,sys; d = json.loads(sys.argv[1])["details"]; print(d["streaming_used"] + ("" if d["storage"] == sys.argv[2] else ", stored in " + d["storage"]))' "$line" "$prec")
                done
                s=$(printf '%s\n' "${step[@]}" | median)
                k=$(printf '%s\n' "${kernel[@]}" | median)
                m=$(printf '%s\n' "${mine[@]}" | median)
                rows+=("$(python3 -c 'import sys
op, ours, prec, n, t, used, s, k, m, power = sys.argv[1:]
s, k, m = float(s), float(k), float(m)
print(f"| {op} / {ours} ({used}) | {prec} | {n}^{power} | {t} | {s:.1f} | {k:.1f} | {m:.1f} | {m / s:.2f} | {m / k:.2f} |")' \
                    "$op" "$ours" "$prec" "$n" "$t" "$used" "$s" "$k" "$m" "$power")")
                echo "${rows[-1]}" >&2
            done
        done
    done
done

header="| lbmpy / ours (streaming) | precision | N | threads | lbmpy step | lbmpy kernel | conduit bench | ours / step | ours / kernel |
|---|---|---|---|---|---|---|---|---|"
table=$(printf '%s\n' "$header" "${rows[@]}")
echo "$table"
if [ -n "${TABLE:-}" ]; then
    stamp="Measured $(date -u +%Y-%m-%d) by \`LATTICE=$lattice OPS=$ops N=$sizes PREC=$precs THREADS=$threads_list REPS=$reps STREAMING=$streaming${storage:+ STORAGE=$storage} scripts/compare-lbmpy.sh\`, medians of $reps alternating rounds, on: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores."
    python3 - "$TABLE" "$stamp" "$table" <<'EOF'
import sys
path, stamp, table = sys.argv[1:]
text = open(path).read()
begin, end = "<!-- compare-lbmpy begin -->", "<!-- compare-lbmpy end -->"
block = f"{begin}\n{stamp}\n\n{table}\n{end}"
if begin in text:
    text = text[: text.index(begin)] + block + text[text.index(end) + len(end):]
else:
    text = text.rstrip("\n") + "\n\n" + block + "\n"
open(path, "w").write(text)
EOF
fi
