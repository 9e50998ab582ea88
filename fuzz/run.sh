#!/usr/bin/env bash
# Builds and runs every fuzz target for SECONDS (default 30) each, one after the other.
# Prints one line per target; exits non-zero if any target crashes (the crasher is in
# fuzz/artifacts/TARGET/). Skips (exit 0) when the nightly toolchain is not installed;
# installs cargo-fuzz when it is missing.
#
#   bash fuzz/run.sh [SECONDS]
#   FUZZ_JOBS=2 bash fuzz/run.sh 600     # build with 2 jobs (default 1)
set -u
secs="${1:-30}"
jobs="${FUZZ_JOBS:-1}"
export CARGO_BUILD_JOBS="$jobs" # cargo-fuzz has no -j for builds; its -j is libFuzzer jobs
here="$(cd "$(dirname "$0")" && pwd)"
cd "$here"
TARGETS="off obj ply stl artifact manifest"

if ! cargo +nightly --version >/dev/null 2>&1; then
    echo "fuzz: skipped: the nightly toolchain (cargo +nightly) is not installed"
    exit 0
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
    echo "fuzz: installing cargo-fuzz"
    cargo install cargo-fuzz --locked -j "$jobs" >/dev/null 2>&1 || {
        echo "fuzz: could not install cargo-fuzz" >&2
        exit 1
    }
fi
# The readers are safe Rust: what the fuzzer finds is panics, huge allocations and
# hangs, which need no sanitizer; building without one is much faster.
# FUZZ_SANITIZER=address runs under AddressSanitizer instead.
san="${FUZZ_SANITIZER:-none}"
log="$here/target/run-logs"
mkdir -p "$log"
if ! cargo +nightly fuzz build -s "$san" >"$log/build.txt" 2>&1; then
    echo "fuzz: build failed (see $log/build.txt):" >&2
    tail -20 "$log/build.txt" >&2
    exit 1
fi
failed=0
for t in $TARGETS; do
    # new inputs go to a scratch corpus under target/, the committed seeds stay small
    work="$here/target/corpus-work/$t"
    mkdir -p "$work" "$here/artifacts/$t"
    if cargo +nightly fuzz run -s "$san" "$t" "$work" "corpus/$t" -- \
        -max_total_time="$secs" -rss_limit_mb=2048 -timeout=10 \
        >"$log/$t.txt" 2>&1; then
        execs="$(grep -o 'Done [0-9]* runs' "$log/$t.txt" | tail -1 | grep -o '[0-9]*')"
        echo "fuzz $t: ok, ${execs:-?} executions in ${secs}s"
    else
        crash="$(grep -o "artifacts/$t/[^ ]*" "$log/$t.txt" | tail -1)"
        echo "fuzz $t: FAILED, crasher ${crash:-unknown} (log $log/$t.txt)"
        failed=1
    fi
done
exit "$failed"
