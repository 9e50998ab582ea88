#!/bin/sh
# Side-by-side shape diameter function: CGAL 5.5.1 (CGAL::sdf_values, single thread)
# against the `sdf` crate (rayon, all cores) at the same ray count and cone.
#
# usage: benches/sdf_vs_cgal.sh [RAYS] [IDS...]      (run from anywhere)
#   RAYS default 25 (CGAL's default), IDS default: 1 21 41 61 81 101 121 141 281 317
# needs: libcgal-dev libgmp-dev libmpfr-dev libboost-dev (CGAL program, built once to
#        $CGAL_BIN, default /tmp/cgal_sdf_bin), python3 with numpy, the PSB
#        (SMCMR_PSB or ../shared/psb/unpack beside the repo).
# Per mesh it prints: faces, Pearson r of raw per-face SDF (faces both sides hit),
# max relative difference, CGAL and our SDF CPU seconds and wall seconds (BVH /
# AABB-tree build included, file reading excluded), CPU and wall ratios CGAL / ours,
# and our million rays per wall second and per CPU second (the latter is what the rays
# per second on N free cores scale from; wall numbers depend on the load). Meshes run one at a time; the load average is
# printed before and after because other processes share the cores.
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
RAYS=${1:-25}
[ $# -gt 0 ] && shift
IDS=${*:-1 21 41 61 81 101 121 141 281 317}
PSB=${SMCMR_PSB:-$("$ROOT/../shared/psb/unpack" "$ROOT/target/psb")}
CGAL_BIN=${CGAL_BIN:-/tmp/cgal_sdf_bin}
OUT=${OUT:-/tmp/sdf_vs_cgal}
mkdir -p "$OUT/cgal" "$OUT/ours"

if [ ! -x "$CGAL_BIN" ]; then
    sh "$ROOT/../shared/tools/cgal_sdf/build.sh" "$CGAL_BIN" >&2
fi
(cd "$ROOT" && cargo build --release -p sdf --example sdf >&2)
OURS="$ROOT/target/release/examples/sdf"

echo "# rays=$RAYS cone=120deg cores=$(nproc) load_before: $(cut -d' ' -f1-3 /proc/loadavg)"
printf 'id\tfaces\tpearson\tmax_rel_diff\tcgal_cpu_s\tours_cpu_s\tcpu_ratio\tcgal_wall_s\tours_wall_s\twall_ratio\tours_Mrays_s\tours_Mrays_cpu_s\tmissed_cgal\tmissed_ours\n'
for id in $IDS; do
    mesh="$PSB/off/$id.off"
    "$CGAL_BIN" "$mesh" "$OUT/cgal" --rays "$RAYS" > /dev/null 2> "$OUT/cgal/$id.log"
    line=$("$OURS" "$mesh" "$OUT/ours/$id.txt" --rays "$RAYS")
    python3 - "$id" "$OUT/cgal/$id.timings.tsv" "$OUT/cgal/$id.sdf_raw.txt" "$OUT/ours/$id.txt" "$line" <<'PY'
import sys, numpy as np
mid, tfile, cfile, ofile, line = sys.argv[1:6]
hdr, row = [l.rstrip('\n').split('\t') for l in open(tfile)][:2]
t = dict(zip(hdr, row))
c_cpu, c_wall = float(t['sdf_cpu_s']), float(t['sdf_wall_s'])
faces, rays, o_wall, o_cpu, mrays, missed = line.split('\t')
c = np.loadtxt(cfile); o = np.loadtxt(ofile)
both = (c >= 0) & (o >= 0)
r = np.corrcoef(c[both], o[both])[0, 1]
rel = np.max(np.abs(c[both] - o[both]) / np.maximum(np.abs(c[both]), 1e-300))
o_wall, o_cpu = float(o_wall), float(o_cpu)
print(f"{mid}\t{faces}\t{r:.6f}\t{rel:.2e}\t{c_cpu:.3f}\t{o_cpu:.3f}\t{c_cpu / o_cpu:.1f}\t{c_wall:.3f}\t{o_wall:.3f}\t{c_wall / o_wall:.1f}\t{float(mrays):.2f}\t{int(faces) * int(rays) / o_cpu / 1e6:.2f}\t{int((c < 0).sum())}\t{missed}")
PY
done | tee "$OUT/table.tsv"
python3 - "$OUT/table.tsv" <<'PY'
import sys, numpy as np
rows = [l.split('\t') for l in open(sys.argv[1]) if l.strip()]
col = lambda i: np.array([float(r[i]) for r in rows])
g = lambda x: float(np.exp(np.mean(np.log(x))))
print(f"# min pearson {col(2).min():.6f}; geometric mean cpu ratio {g(col(6)):.1f}x, wall ratio {g(col(9)):.1f}x; "
      f"Mrays/s min {col(10).min():.2f} median {np.median(col(10)):.2f}; "
      f"Mrays per CPU-s min {col(11).min():.2f} median {np.median(col(11)):.2f}")
PY
echo "# load_after: $(cut -d' ' -f1-3 /proc/loadavg)"
