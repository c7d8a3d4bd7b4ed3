#!/usr/bin/env bash
# Regenerates the UFF 58/58b fixtures with pyuff (from PyPI, in a throw-away venv under the
# cargo target dir) and checks the Rust reader against the exact values pyuff wrote.
#   tests/uff/run.sh            fixtures in a temp dir, then the check
#   tests/uff/run.sh --update   also refresh the committed fixtures in tests/data/uff/
# Then the other way round: boresim's own UFF 58 exports (`boresim run JOB --format uff58`) of a modal receptance
# and of a sweep, read by pyuff and compared with the result documents (read_exports.py).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
crate="$(cd "$here/../.." && pwd)"
target="${CARGO_TARGET_DIR:-$crate/target}"
venv="$target/pyuff-venv"
if [[ "${1:-}" == "--update" ]]; then
  out="$crate/tests/data/uff"
else
  out="$(mktemp -d)"
fi
if [[ ! -x "$venv/bin/python" ]]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet pyuff
"$venv/bin/python" "$here/make_fixtures.py" "$out"
BORESIM_UFF_FIXTURES="$out" cargo test --manifest-path "$crate/Cargo.toml" --test integration uff_pyuff:: -- --nocapture

bin="${BORESIM_BIN:-$target/debug/boresim}"
[[ -x "$bin" ]] || cargo build -q --manifest-path "$crate/Cargo.toml" --bin boresim
exports="$(mktemp -d)"
for job in modal_frf:modal sweep:sweep; do
  "$bin" run "$here/jobs/${job%%:*}.json" --quiet --out "$exports/${job##*:}.json"
  "$bin" run "$here/jobs/${job%%:*}.json" --quiet --format uff58 --out "$exports/${job##*:}.uff"
done
"$venv/bin/python" "$here/read_exports.py" "$exports"
