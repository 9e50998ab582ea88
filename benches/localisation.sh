#!/usr/bin/env bash
# Counts localised eigenvectors of the affinity matrix over benchmark meshes: runs
# `smcmr spectra` (defaults: k = 15, sigma = 0.5) on each mesh, exports the vectors and
# prints, per mesh below the threshold and in total, the participation ratio
# PR = (sum v^2)^2 / (n sum v^4) (1 for a uniform vector, 1/n for a single-vertex mode)
# and PR * n, the effective number of vertices a vector lives on.
#
# Usage: benches/localisation.sh [all | R/M]   (default all 304; "1/4": ids = 1 mod 4)
# Env:   SMCMR (binary, default target/release/smcmr, built if missing), SMCMR_PSB
#        (benchmark folder), PR_MIN (default 0.01). Needs python3 with numpy.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
psb="${SMCMR_PSB:-}"
if [[ -z "$psb" ]]; then
    if [[ -d "$root/target/psb/off" ]]; then psb="$root/target/psb"; else psb="$("$root/../shared/psb/unpack")"; fi
fi
bin="${SMCMR:-$root/target/release/smcmr}"
[[ -x "$bin" ]] || (cd "$root" && cargo build --release -q -p smcmr)
sel="${1:-all}"
if [[ "$sel" == all ]]; then r=0; m=1; else r="${sel%/*}"; m="${sel#*/}"; fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
for id in $(awk -v r="$r" -v m="$m" 'NR > 1 && $1 % m == r {print $1}' "$psb/meshes.tsv"); do
    "$bin" -q spectra "$psb/off/$id.off" -o "$tmp/e.art"
    "$bin" -q export "$tmp/e.art" -o "$tmp/$id.npy"
done
python3 - "$tmp" "${PR_MIN:-0.01}" <<'PY'
import glob, os, sys
import numpy as np
d, pr_min = sys.argv[1], float(sys.argv[2])
rows = []
for f in glob.glob(os.path.join(d, "*.npy")):
    if f.endswith(".eigenvalues.npy"):
        continue
    x = np.load(f)
    n = x.shape[0]
    pr = (x**2).sum(0) ** 2 / (n * (x**4).sum(0))
    rows.append((int(os.path.basename(f)[:-4]), n, pr))
rows.sort()
bad = [(i, n, pr) for i, n, pr in rows if pr.min() < pr_min]
print(f"{'mesh':>5} {'n':>6} {'#PR<min':>8} {'min PR':>9} {'PR*n':>8}")
for i, n, pr in bad:
    print(f"{i:>5} {n:>6} {int((pr < pr_min).sum()):>8} {pr.min():>9.5f} {pr.min() * n:>8.1f}")
least = min(rows, key=lambda r: r[2].min() * r[1])
few = sum(1 for i, n, pr in rows if (pr * n).min() < 20)
print(f"{len(bad)} of {len(rows)} meshes have an eigenvector with PR < {pr_min}, "
      f"{few} one on fewer than 20 vertices (PR * n < 20); "
      f"smallest PR * n: {least[2].min() * least[1]:.1f} (mesh {least[0]})")
PY
