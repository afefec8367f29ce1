#!/usr/bin/env bash
# Regenerates the figures of the README's "Validation at a glance" table: runs each validation
# command with --json and prints the table's rows as markdown (about 3 minutes on 2 cores).
# With --long it also runs the KBC cavities at Re 3200 (N = 129, ~4 min) and Re 5000 (N = 257,
# ~45 min), and the alpha entropic one at Re 3200 (~4 min). Usage: scripts/readme-figures.sh [--long] [path/to/conduit]
set -euo pipefail
cd "$(dirname "$0")/.."
long=false
if [[ "${1:-}" == "--long" ]]; then long=true; shift; fi
conduit="${1:-./target/release/conduit}"
if [[ ! -x "$conduit" ]]; then
    cargo build --release -p conduit-app --bin conduit
fi
json() { "$conduit" --json "$@" 2>/dev/null || true; }
row() { # case, reference, python expression over the report `r`
    local case="$1" reference="$2" expr="$3"
    shift 3
    json "$@" | python3 -c "
import json, sys
r = json.load(sys.stdin)
e, d = r['error'], r['details']
print('| \`$case\` | $reference | ' + ($expr) + (' |' if r['passed'] else ' (not passed) |'))
"
}
echo "| case (\`conduit validate ...\`) | reference | measured |"
echo "|---|---|---|"
row "taylor-green --convergence" "analytical decay" \
    "'L2 error ' + ' / '.join(f\"{x['l2_velocity']:.2e}\" for x in d['runs']) + f\", observed order {e['order']:.3f}\"" \
    validate taylor-green --convergence
row "poiseuille --n 32 --tau 0.9330127018922193" "analytical profile" "f\"L2 error {e['l2_velocity']:.1e} (BGK at the magic tau 1/2 + sqrt(3/16))\"" \
    validate poiseuille --n 32 --tau 0.9330127018922193
row "couette" "analytical profile" "f\"L2 error {e['l2_velocity']:.1e}\"" validate couette
for re in 100 1000; do
    row "cavity --re $re" "Ghia, Ghia & Shin (1982)" \
        "f\"largest centreline error du {e['max_du_ghia']:.4f}, dv {e['max_dv_ghia']:.4f} of the lid speed\"" \
        validate cavity --re "$re"
done
if $long; then
    row "cavity --re 3200 --operator kbc" "Ghia et al. (1982)" \
        "f\"du {e['max_du_ghia']:.4f}, dv {e['max_dv_ghia']:.4f}\"" validate cavity --re 3200 --operator kbc
    row "cavity --re 3200 --operator entropic" "Ghia et al. (1982)" \
        "f\"du {e['max_du_ghia']:.4f}, dv {e['max_dv_ghia']:.4f} (limiter {d['entropic']['entropy_limit']})\"" validate cavity --re 3200 --operator entropic
    row "cavity --re 5000 --n 257 --operator kbc" "Ghia et al. (1982)" \
        "f\"du {e['max_du_ghia']:.4f}, dv {e['max_dv_ghia']:.4f}\"" validate cavity --re 5000 --n 257 --operator kbc
fi
row "cylinder --case 2d-1" "Schaefer & Turek (1996)" "f\"cD {e['cd']:.3f}, cL {e['cl']:.4f}\"" validate cylinder --case 2d-1
row "cylinder --case 2d-2" "Schaefer & Turek (1996)" \
    "f\"St {e['strouhal']:.4f}, cD max {e['cd_max']:.3f}, cL max {e['cl_max']:.3f}\"" validate cylinder --case 2d-2
row "cylinder --case 2d-3" "Schaefer & Turek (1996), John (2004)" \
    "f\"cD max {e['cd_max']:.3f}, cL max {e['cl_max']:.4f}, dp(8 s) {e['dp_end']:.4f}\"" validate cylinder --case 2d-3
row "shear-layer --re 30000 --operator entropic" "stays finite where BGK and TRT diverge" \
    "f\"E/E0 = {e['kinetic_energy_ratio']:.3f}\"" \
    validate shear-layer --re 30000 --operator entropic
row "sedimentation --density-ratio 1.5 --width 4 --length 12 --re-ref 2 --tau 1 --n 8,16,24" \
    "Faxen (1946) drag between two walls" \
    "f\"settled speed {100 * e['settled_vs_stokes']:+.2f}% from Faxen at 24 cells per diameter, order {e.get('stokes_observed_order', float('nan')):.1f}\"" \
    validate sedimentation --density-ratio 1.5 --width 4 --length 12 --re-ref 2 --tau 1 --n 8,16,24
