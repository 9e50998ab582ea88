#!/bin/sh
# Side-by-side ray casters of the per-face SDF: the `sdf` crate's own SAH BVH against
# Embree 3.13 (Debian's libembree-dev, through the `embree3` crate, cargo feature
# `embree`), same rays, same cone, same threads (all cores), scene build included.
#
# usage: benches/sdf_bvh_vs_embree.sh [RAYS] [IDS...]
#   RAYS default 30 (our default), IDS default: 1 21 41 61 81 101 121 141 281 317
# env:   REPS (default 3) runs per backend and mesh, the median wall time is reported.
# needs: libembree-dev (apt-get install libembree-dev), python3 with numpy, the PSB.
# Prints per mesh: faces, wall seconds of each (median of REPS, alternating runs), the
# ratio embree / bvh (> 1: ours is faster), million rays per second of each, and the
# Pearson r and largest relative difference between the two raw fields.
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
RAYS=${1:-30}
[ $# -gt 0 ] && shift
IDS=${*:-1 21 41 61 81 101 121 141 281 317}
REPS=${REPS:-3}
PSB=${SMCMR_PSB:-$("$ROOT/../shared/psb/unpack" "$ROOT/target/psb")}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
(cd "$ROOT" && cargo build --release -q -p sdf --features embree --example sdf >&2)
BIN="$ROOT/target/release/examples/sdf"
echo "# rays=$RAYS cone=120deg cores=$(nproc) reps=$REPS load_before: $(cut -d' ' -f1-3 /proc/loadavg)"
printf 'id\tfaces\tbvh_wall_s\tembree_wall_s\tembree/bvh\tbvh_Mrays_s\tembree_Mrays_s\tpearson\tmax_rel_diff\n'
for id in $IDS; do
    mesh="$PSB/off/$id.off"
    : > "$OUT/bvh.t"; : > "$OUT/embree.t"
    r=0
    while [ "$r" -lt "$REPS" ]; do
        for b in bvh embree; do
            "$BIN" "$mesh" "$OUT/$b.txt" --rays "$RAYS" --backend "$b" | cut -f1,3 >> "$OUT/$b.t"
        done
        r=$((r + 1))
    done
    python3 - "$id" "$RAYS" "$OUT" <<'PY'
import sys, numpy as np
mid, rays, d = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def med(b):
    rows = [l.split() for l in open(f"{d}/{b}.t")]
    return int(rows[0][0]), float(np.median([float(r[1]) for r in rows]))
faces, tb = med("bvh"); _, te = med("embree")
a = np.loadtxt(f"{d}/bvh.txt"); e = np.loadtxt(f"{d}/embree.txt")
both = (a >= 0) & (e >= 0)
r = np.corrcoef(a[both], e[both])[0, 1]
rel = np.max(np.abs(a[both] - e[both]) / np.abs(a[both]))
m = faces * rays / 1e6
print(f"{mid}\t{faces}\t{tb:.3f}\t{te:.3f}\t{te / tb:.2f}\t{m / tb:.2f}\t{m / te:.2f}\t{r:.7f}\t{rel:.1e}")
PY
done | tee "$OUT/table.tsv"
python3 - "$OUT/table.tsv" <<'PY'
import sys, numpy as np
rows = [l.split('\t') for l in open(sys.argv[1]) if l.strip()]
col = lambda i: np.array([float(r[i]) for r in rows])
print(f"# embree/bvh wall: geometric mean {np.exp(np.mean(np.log(col(4)))):.2f}, "
      f"min {col(4).min():.2f}, max {col(4).max():.2f}; min pearson {col(7).min():.7f}")
PY
