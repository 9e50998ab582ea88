#!/usr/bin/env bash
# Builds and tests the Python package in a fresh virtual environment:
#   crates/smcmr-py/run_tests.sh [PYTEST ARGS...]      (from any directory)
# Creates (or reuses) the venv $SMCMR_PY_VENV (default: target/py-venv under the repository
# root), runs `pip install ./crates/smcmr-py trimesh pytest numpy` (maturin comes from PyPI
# through pip's build isolation; the release build of the extension dominates the time),
# then pytest on crates/smcmr-py/tests. Exits non-zero when the install fails, a test
# fails, or no test was collected (pytest's exit code 5).
# Environment: PYTHON (default python3, >= 3.9), SMCMR_PSB (unpacked benchmark; default:
# unpack ../shared/psb next to the repository if it exists, else the benchmark tests skip),
# SMCMR_BIN (the smcmr CLI the parity tests compare with; default target/release/smcmr),
# CARGO_BUILD_JOBS (passed on to cargo).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
cd "$repo"
python=${PYTHON:-python3}
venv=${SMCMR_PY_VENV:-$repo/target/py-venv}

if [[ -z ${SMCMR_PSB:-} && -x $repo/../shared/psb/unpack ]]; then
  SMCMR_PSB=$("$repo/../shared/psb/unpack" "$repo/target/psb")
  export SMCMR_PSB
fi

[[ -x $venv/bin/python ]] || "$python" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check ./crates/smcmr-py trimesh pytest numpy

cd "$here"
set +e
"$venv/bin/python" -m pytest -ra tests "$@"
rc=$?
set -e
if [[ $rc -eq 5 ]]; then
  echo "run_tests.sh: pytest collected no tests" >&2
  exit 1
fi
exit "$rc"
