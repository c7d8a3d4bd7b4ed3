#!/usr/bin/env bash
# Browser test of the embedded web page: headless Chromium (Debian's chromium + chromium-driver) driven by selenium 4
# through tests/browser/drive.py against a live `boresim serve` on a free port with a temporary SQLite file.
# Checks the safe-depth form, job progress in the list, one succeeded job of every kind with its plots (recordings
# uploaded through the page), cancelling from the list, and that the page logs no console error.
# Screenshots go to target/browser/; with --update-screenshots also to tests/browser/screenshots/.
#
#   bash tests/browser/run.sh [--update-screenshots]   # uses target/debug/boresim (built if missing); BORESIM_BIN overrides
set -euo pipefail
cd "$(dirname "$0")/../.."
out=target/browser
venv=target/browser-venv
mkdir -p "$out"

if [ ! -x /usr/bin/chromium ] || [ ! -x /usr/bin/chromedriver ]; then
  echo "== installing chromium and chromium-driver"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null
fi
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import selenium, PIL" 2>/dev/null; then
  echo "== installing selenium (and pillow, to keep the screenshots small) into $venv"
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q selenium pillow
fi

bin=${BORESIM_BIN:-target/debug/boresim}
[ -x "$bin" ] || cargo build -q --bin boresim
# the page is embedded at build time: a binary older than the page tests an older page
for f in src/service/page/*; do
  [ "$f" -nt "$bin" ] && echo "warning: $f is newer than $bin (rebuild: cargo build --bin boresim)"
done
data=$(mktemp -d)
"$bin" serve --addr 127.0.0.1:0 --data-dir "$data" --worker-threads 2 >"$out/server.stdout" 2>"$out/server.log" &
server=$!
cleanup() { kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; rm -rf "$data"; }
trap cleanup EXIT
for _ in $(seq 1 100); do grep -q "listening on" "$out/server.stdout" 2>/dev/null && break; sleep 0.1; done
base=$(sed -n 's/^boresim listening on //p' "$out/server.stdout")
[ -n "$base" ] || { echo "server did not start"; cat "$out/server.log"; exit 1; }
echo "== browser test against $base (server log: $out/server.log)"

# selenium-manager must never look for a driver on the internet: the driver and browser are given explicitly
export SE_OFFLINE=true
"$venv/bin/python" tests/browser/drive.py "$base" "$@"
