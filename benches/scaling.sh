#!/usr/bin/env bash
# Growth of every stage with mesh size: subdivides a benchmark mesh (default 317, 27.7k
# vertices) 1, 2 and 3 times by midpoint subdivision (about 110k, 440k and 1.8M vertices),
# segments each in both modes on all cores, and prints per-stage seconds, peak memory and
# the growth exponent of each stage between consecutive sizes (log t2/t1 / log n2/n1) and
# from the smallest size to the largest. Each run is repeated REPEATS times (default 3), in
# rounds over all sizes, and each stage's time is its fastest repeat: one-shot times of
# short stages (13 ms) and runs in a slow phase of this shared machine made single
# exponents swing by 0.2-0.5.
#
#   benches/scaling.sh [MESH_ID] [LEVELS]      e.g. benches/scaling.sh 317 "1 2"
#   REPEATS=1 benches/scaling.sh               (one run per size, about a third of the time)
#
# Needs: a release build (cargo build --release), python3 with trimesh (pip install
# trimesh), GNU time (/usr/bin/time), the benchmark (../shared/psb or $SMCMR_PSB).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BIN="$ROOT/target/release/smcmr"
ID="${1:-317}"
LEVELS="${2:-1 2 3}"
PSB="${SMCMR_PSB:-$("$ROOT/../shared/psb/unpack")}"
OUT="${OUT:-$ROOT/target/scaling}"
REPEATS="${REPEATS:-3}"
mkdir -p "$OUT"
[[ -x "$BIN" ]] || { echo "scaling.sh: build first: cargo build --release" >&2; exit 1; }

for l in $LEVELS; do
  f="$OUT/${ID}_s$l.off"
  [[ -f "$f" ]] || python3 - "$PSB/off/$ID.off" "$f" "$l" <<'EOF'
import sys, trimesh
m = trimesh.load(sys.argv[1], process=False)
v, f = m.vertices, m.faces
for _ in range(int(sys.argv[3])):
    v, f = trimesh.remesh.subdivide(v, f)
trimesh.Trimesh(v, f, process=False).export(sys.argv[2])
EOF
done

# vertex counts, read once per size (a 1.8M-vertex OFF takes seconds to parse)
declare -A NV
for l in $LEVELS; do
  NV[$l]=$("$BIN" info --json "$OUT/${ID}_s$l.off" | python3 -c "import json,sys; print(json.load(sys.stdin)['vertices'])")
done

table="$OUT/stages.tsv"
echo -e "mode\tvertices\trepeat\tstage\tseconds\tpeak_MB" > "$table"
# the repeats are the outer loop: every size is run once per round, so a slow phase of the
# machine (minutes long) slows all sizes of a round instead of every repeat of one size
for r in $(seq 1 "$REPEATS"); do
  for mode in spectral sdf; do
    for l in $LEVELS; do
      f="$OUT/${ID}_s$l.off"
      n=${NV[$l]}
      log="$OUT/${mode}_s${l}_r$r.log"
      # no cache: every stage computes; -v prints one line per stage
      /usr/bin/time -f "peak_kb %M" "$BIN" -v segment "$f" --feature "$mode" -k 6 --seg-only \
        -o "$OUT/seg_${mode}_s$l" 2> "$log" >/dev/null
      peak=$(awk '/^peak_kb/ {printf "%.0f", $2/1024}' "$log")
      # stage lines: "HH:MM:SS.mmm FILE: STAGE SECONDSs"
      grep -E '^[0-9]{2}:[0-9]{2}:[0-9]{2}\.[0-9]{3} ' "$log" | awk -v m="$mode" -v n="$n" -v r="$r" -v p="$peak" \
        '{s=$(NF); sub("s$","",s); printf "%s\t%s\t%s\t%s\t%s\t%s\n", m, n, r, $(NF-1), s, p}' >> "$table"
      echo "$mode, $n vertices, repeat $r: peak $peak MB" >&2
    done
  done
done

python3 - "$table" <<'EOF'
import sys, math, collections
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1])][1:]
t = collections.defaultdict(dict)
peak = collections.defaultdict(int)
for mode, n, rep, stage, s, p in rows:
    # the fastest repeat of each stage; the largest peak
    cur = t[(mode, stage)].get(int(n))
    t[(mode, stage)][int(n)] = float(s) if cur is None else min(cur, float(s))
    peak[(mode, int(n))] = max(peak[(mode, int(n))], int(p))
for (mode, stage), by_n in sorted(t.items()):
    ns = sorted(by_n)
    cells = [f"{n}: {by_n[n]:.3f}s" for n in ns]
    exp = lambda a, b: f"{math.log(by_n[b] / by_n[a]) / math.log(b / a):.2f}"
    exps = [exp(a, b) for a, b in zip(ns, ns[1:]) if by_n[a] > 0 and by_n[b] > 0]
    whole = (f", {ns[0]} to {ns[-1]}: {exp(ns[0], ns[-1])}"
             if len(ns) > 2 and by_n[ns[0]] > 0 and by_n[ns[-1]] > 0 else "")
    print(f"{mode:8} {stage:10} " + "  ".join(cells) + ("  exponents " + " ".join(exps) + whole if exps else ""))
for (mode, n), p in sorted(peak.items()):
    print(f"{mode:8} peak memory at {n} vertices: {p} MB")
EOF
