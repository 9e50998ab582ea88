#!/usr/bin/env bash
# Compares the step-1 schemes of smcmr-solve (paper PFB, IRLS-CG, exact Cholesky lagged
# diffusivity) on a few benchmark meshes: initial and final J (eq. 4.1), J_final/J0, the
# stationarity residual |grad J| and wall time, via crates/smcmr-solve/examples/schemes.rs.
# The input field is a stand-in (the eigenvectors are not available to this crate): 5
# channels from the vertex coordinates (x, y, z, xy, yz), each scaled to [-1, 1].
#
# Usage: benches/schemes.sh [MESH_ID ...]   (default: 241 1 317, i.e. 3.5k, 4.7k, 27.7k vertices)
# Env:   SMCMR_PSB overrides the benchmark folder; CHANNELS (default 5), ALPHA (default 10);
#        RAYON_NUM_THREADS as usual (channels run in parallel).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
psb="${SMCMR_PSB:-}"
if [[ -z "$psb" ]]; then
    if [[ -d "$root/target/psb/off" ]]; then psb="$root/target/psb"; else psb="$("$root/../shared/psb/unpack")"; fi
fi
ids=("$@")
[[ ${#ids[@]} -eq 0 ]] && ids=(241 1 317)
(cd "$root" && cargo build --release -q -p smcmr-solve --example schemes)
"$root/target/release/examples/schemes" --psb "$psb" --channels "${CHANNELS:-5}" --alpha "${ALPHA:-10}" "${ids[@]}"
