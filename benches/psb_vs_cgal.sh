#!/bin/sh
# The whole benchmark, side by side in one run on this machine: CGAL 5.5.1's SDF
# segmentation (cgal_sdf: sdf_values + postprocessing + segmentation_from_sdf_values,
# K = k_mode, default lambda 0.26, 25 rays; one process per mesh, two at a time on 2 cores)
# against `smcmr psb` (all cores) in the spectral and sdf modes without the crease
# refinement (as the issues measured them) and in the default mode (spectral+sdf, crease
# refinement), each from scratch twice: the segmentation alone (`--no-eval`, the work
# CGAL's run does) and scored against the human segmentations (which CGAL's time does not
# include). Prints wall seconds, both ratios and the scores.
#
# usage: benches/psb_vs_cgal.sh [IDS_FILE]      (default: all ids of meshes.tsv)
# needs: libcgal-dev libgmp-dev libmpfr-dev libboost-dev for the CGAL program
#        (built once to $CGAL_BIN, default /tmp/cgal_sdf_bin), ../shared beside the repo.
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
SHARED="$ROOT/../shared"
PSB=${SMCMR_PSB:-$("$SHARED/psb/unpack" "$ROOT/target/psb")}
CGAL_BIN=${CGAL_BIN:-/tmp/cgal_sdf_bin}
OUT=${OUT:-/tmp/psb_vs_cgal}
JOBS=${JOBS:-2}
rm -rf "$OUT"; mkdir -p "$OUT"
[ -x "$CGAL_BIN" ] || sh "$SHARED/tools/cgal_sdf/build.sh" "$CGAL_BIN" >&2
(cd "$ROOT" && cargo build --release -p smcmr >&2)
IDS=${1:-}
if [ -z "$IDS" ]; then IDS="$OUT/ids.txt"; awk 'NR>1 {print $1}' "$PSB/meshes.tsv" > "$IDS"; fi
awk 'NR>1 {print $1"\t"$6}' "$PSB/meshes.tsv" > "$OUT/k.tsv"
now() { python3 -c 'import time; print(time.time())'; }
# the hypervisor's steal time (from /proc/stat) per phase: on a shared VM, the share of the
# cores' time another guest took; a phase measured under more steal looks slower
mark() { echo "$(now) $(awk '/^cpu / {t=0; for (i=2; i<=NF; i++) t+=$i; print $9, t}' /proc/stat)" >> "$OUT/marks.txt"; }

mark
t0=$(now)
sh "$SHARED/tools/cgal_sdf/run_psb.sh" "$CGAL_BIN" "$PSB/off" "$OUT/k.tsv" "$IDS" "$OUT/cgal" "$JOBS" 0.26
t1=$(now); mark
idlist=$(paste -sd, "$IDS")
# each mode twice, from scratch: first the segmentation alone (`--no-eval`: what CGAL's
# run does, like for like), then the same run scored (as the issues measured it)
run_mode() { # name, then the mode's flags
    name=$1; shift
    "$ROOT/target/release/smcmr" -q psb --psb "$PSB" --ids "$idlist" --no-eval "$@" -o "$OUT/$name-noeval" > "$OUT/$name-noeval.txt"
    now >> "$OUT/t.txt"; mark
    "$ROOT/target/release/smcmr" -q psb --psb "$PSB" --ids "$idlist" "$@" -o "$OUT/$name" > "$OUT/$name.txt"
    now >> "$OUT/t.txt"; mark
}
now > "$OUT/t.txt"
# the two single modes as the issues measured them (before the crease refinement)
run_mode spectral --feature spectral --refine none
run_mode sdf --feature sdf --refine none
# the default mode
run_mode default
python3 - "$t0" "$t1" "$OUT" <<'PY2'
import sys, glob
t0, t1 = map(float, sys.argv[1:3]); out = sys.argv[3]
t = [float(l) for l in open(out + "/t.txt")]
cpu = 0.0
for f in glob.glob(out + "/cgal/logs/*.out"):
    parts = open(f).read().split()
    if len(parts) >= 5:
        cpu += float(parts[2]) + float(parts[3]) + sum(float(x) for x in parts[4].split(","))
cgal = t1 - t0
print(f"CGAL: {cgal:.1f} s wall on the cores given ({cpu:.1f} s CPU summed)")
for i, name in enumerate(("spectral", "sdf", "default")):
    seg = t[2 * i + 1] - t[2 * i]
    scored = t[2 * i + 2] - t[2 * i + 1]
    print(f"smcmr {name}: segmentation alone {seg:.1f} s wall, CGAL wall / ours = {cgal / seg:.2f}x; "
          f"with scoring {scored:.1f} s wall, {cgal / scored:.2f}x (CGAL CPU sum / our wall: {cpu / seg:.2f}x, {cpu / scored:.2f}x)")
    print("   ", open(f"{out}/{name}.txt").read().strip())
marks = [list(map(float, l.split())) for l in open(out + "/marks.txt")]
steal = [100 * (b[1] - a[1]) / max(b[2] - a[2], 1) for a, b in zip(marks, marks[1:])]
names = ["CGAL"] + [f"{m}{s}" for m in ("spectral", "sdf", "default") for s in (" alone", " scored")]
print("hypervisor steal (% of CPU time): " + ", ".join(f"{n} {v:.0f}" for n, v in zip(names, steal)))
PY2
