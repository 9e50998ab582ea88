#!/usr/bin/env bash
# Real-browser test of `smcmr view`: Debian's chromium (installed when missing, as root),
# driven by playwright-core (web/test/browser.mjs). On the fixture mesh: the token, path
# traversal, the K slider against the page's part count and the screenshot's colours, the
# feature switch, a heat map, a download, Ctrl-C. On the largest benchmark mesh (skipped
# with a message without SMCMR_PSB or ../shared): the K-change latency (median under
# 150 ms) and docs/viewer.png. Exits non-zero on any failure.
# Usage: crates/viewer/browser_test.sh   (SMCMR_BIN overrides target/debug/smcmr)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
start=$SECONDS

if ! [[ -x /usr/bin/chromium ]]; then
  if [[ "$(id -u)" == 0 ]]; then
    echo "installing Debian's chromium..."
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) >/dev/null
  else
    echo "error: /usr/bin/chromium is missing and we are not root to install it" >&2
    exit 1
  fi
fi

cd "$here/web"
if ! [[ -d node_modules/playwright-core && -d node_modules/pngjs ]]; then
  npm ci --no-audit --no-fund --loglevel=error
fi

bin="${SMCMR_BIN:-$root/target/debug/smcmr}"
if ! [[ -x "$bin" ]]; then
  (cd "$root" && cargo build -p smcmr)
fi

psb="${SMCMR_PSB:-}"
if [[ -z "$psb" && -x "$root/../shared/psb/unpack" ]]; then
  psb="$("$root/../shared/psb/unpack" "$root/target/psb")"
fi
big=""
if [[ -n "$psb" && -f "$psb/meshes.tsv" ]]; then
  id="$(awk -F'\t' 'NR>1{print $4, $1}' "$psb/meshes.tsv" | sort -n | tail -1 | cut -d' ' -f2)"
  big="$psb/off/$id.off"
fi

cache="$root/target/view-test-cache"
mkdir -p "$cache"
SMCMR_BIN="$bin" FIXTURE="$root/fixtures/dumbbell.ply" BIG_MESH="$big" CACHE_DIR="$cache" \
  SCREENSHOT="$root/docs/viewer.png" node test/browser.mjs
echo "browser_test.sh: $((SECONDS - start)) s"
