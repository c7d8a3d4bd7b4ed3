#!/usr/bin/env bash
# Regenerates the UFF 58/58b fixtures with pyuff (from PyPI, in a throw-away venv under the
# cargo target dir) and checks the Rust reader against the exact values pyuff wrote.
#   tests/uff/run.sh            fixtures in a temp dir, then the check
#   tests/uff/run.sh --update   also refresh the committed fixtures in tests/data/uff/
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
