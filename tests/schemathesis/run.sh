#!/usr/bin/env bash
# API fuzzing with schemathesis against the live server: every response must conform to openapi/openapi.json
# (status codes, content types, headers, bodies), no 5xx, invalid input rejected, missing auth refused.
# Creates a venv under target/ (pip install schemathesis), starts `boresim serve` on a free port with a temporary
# SQLite file and API keys on, runs at least MIN_REQUESTS requests, and fails on any finding or on too few requests.
#
#   bash tests/schemathesis/run.sh            # uses target/debug/boresim (built if missing); BORESIM_BIN overrides
set -euo pipefail
cd "$(dirname "$0")/../.."
MIN_REQUESTS=${MIN_REQUESTS:-2000}
MAX_EXAMPLES=${MAX_EXAMPLES:-60}
out=target/schemathesis
venv=target/schemathesis-venv
mkdir -p "$out"
if [ ! -x "$venv/bin/schemathesis" ]; then
  echo "== installing schemathesis into $venv"
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q schemathesis
fi
"$venv/bin/schemathesis" --version

bin=${BORESIM_BIN:-target/debug/boresim}
[ -x "$bin" ] || cargo build -q --bin boresim
data=$(mktemp -d)
key="schemathesis-$(date +%s)"
"$bin" serve --addr 127.0.0.1:0 --data-dir "$data" --api-keys "$key" --worker-threads 1 \
  --max-work-units 1e5 --sync-max-work-units 200 --sync-timeout-secs 20 \
  >"$out/server.stdout" 2>"$out/server.log" &
server=$!
cleanup() { kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; rm -rf "$data"; }
trap cleanup EXIT
for _ in $(seq 1 100); do grep -q "listening on" "$out/server.stdout" 2>/dev/null && break; sleep 0.1; done
base=$(sed -n 's/^boresim listening on //p' "$out/server.stdout")
[ -n "$base" ] || { echo "server did not start"; cat "$out/server.log"; exit 1; }
echo "== schemathesis against $base (server log: $out/server.log)"

# tests/schemathesis/baseline.json holds accepted known findings (each documented in README, "schemathesis"):
# today none (the one it held, ST201 — serde taking a JSON array for a struct — is fixed in service::extract).
# Regenerate with BASELINE_UPDATE=1.
# Two checks are excluded, by design of the API:
# * positive_data_acceptance: physically invalid values (a bore wider than the bar, k <= 0, …) are valid
#   JSON-Schema values that the API must reject with 422; JSON Schema cannot express the physics.
# * use_after_free: DELETE /v1/jobs/{id} *cancels* a job; the cancelled job stays readable (status `cancelled`)
#   so that clients can see how it ended. It is not a deletion, so a later GET answering 200 is correct.
set +e
"$venv/bin/schemathesis" run "$base/openapi.json" \
  --checks all --exclude-checks positive_data_acceptance,use_after_free \
  -H "Authorization: Bearer $key" \
  --max-examples "$MAX_EXAMPLES" --seed 20261213 --workers 2 --request-timeout 60 \
  --suppress-health-check all --baseline tests/schemathesis/baseline.json ${BASELINE_UPDATE:+--baseline-update} \
  --report har --report-har-path "$out/requests.har" --report junit --report-junit-path "$out/junit.xml"
status=$?
set -e
requests=$(python3 -c "import json,sys; print(len(json.load(open(sys.argv[1]))['log']['entries']))" "$out/requests.har")
fivexx=$(python3 -c "import json,sys; print(sum(1 for e in json.load(open(sys.argv[1]))['log']['entries'] if e['response']['status'] >= 500))" "$out/requests.har")
echo "== schemathesis: $requests requests, $fivexx with status >= 500, exit status $status"
[ "$status" -eq 0 ] || { echo "schemathesis reported findings"; exit 1; }
[ "$fivexx" -eq 0 ] || { echo "server errors (5xx) were answered"; exit 1; }
[ "$requests" -ge "$MIN_REQUESTS" ] || { echo "only $requests requests (< $MIN_REQUESTS)"; exit 1; }
echo "== schemathesis passed"
