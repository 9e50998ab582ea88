#!/usr/bin/env bash
# Times affinity_spectra::smallest_eigenpairs (k = 15 non-trivial pairs) against SciPy's
# eigsh(L, k=16, sigma=-1e-8) (the same 15 plus the trivial zero pair) on the same
# affinity matrix, one thread each, and prints both times and the ratio.
#
# Usage: benches/eigs_vs_scipy.sh [MESH_ID ...]   (default: 317, the largest mesh)
# Env:   REPS (default 3) runs per side, median reported; SMCMR_PSB overrides the
#        benchmark folder. Needs python3 with numpy and scipy (pip install numpy scipy).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
psb="${SMCMR_PSB:-}"
if [[ -z "$psb" ]]; then
    if [[ -d "$root/target/psb/off" ]]; then psb="$root/target/psb"; else psb="$("$root/../shared/psb/unpack")"; fi
fi
reps="${REPS:-3}"
ids=("$@")
[[ ${#ids[@]} -eq 0 ]] && ids=(317)
export RAYON_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
(cd "$root" && cargo build --release -q -p affinity-spectra --example eigs)
bin="$root/target/release/examples/eigs"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
printf "%-6s %8s %10s %10s %10s %10s %8s %8s %12s\n" mesh n ours_s scipy_s ours_cpu scipy_cpu ratio cpu_ratio max_rel_dlam
for id in "${ids[@]}"; do
    off="$psb/off/$id.off"
    out="$("$bin" "$off" --mtx "$tmp/$id.mtx" --reps "$reps")"
    py="$(python3 "$root/benches/eigs_vs_scipy.py" "$tmp/$id.mtx" --k 16 --reps "$reps")"
    python3 - "$id" <<PY
import sys
ours = dict(l.split(" ", 1) for l in """$out""".splitlines())
sp = dict(l.split(" ", 1) for l in """$py""".splitlines())
a = [float(x) for x in ours["values"].split()]
b = sorted(float(x) for x in sp["scipy_values"].split())[1:]
d = max(abs(x - y) / max(abs(y), 1e-300) for x, y in zip(a, b))
o, s = float(ours["eigs_s"]), float(sp["scipy_s"])
oc, sc = float(ours["eigs_cpu_s"]), float(sp["scipy_cpu_s"])
print(f"{sys.argv[1]:<6} {ours['n']:>8} {o:>10.4f} {s:>10.4f} {oc:>10.3f} {sc:>10.3f} {s / o:>8.2f} {sc / max(oc, 1e-9):>8.2f} {d:>12.2e}")
PY
done
