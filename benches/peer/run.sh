#!/usr/bin/env bash
# boresim against the compiled peer, side by side (see compare.py). Makes a venv with the peer's dependencies under
# target/ (pip: numpy scipy numba mpmath) and the release binary if missing, then runs compare.py with its arguments.
#   bash benches/peer/run.sh [--omega 0.90 0.98] [--starts 5] [--ld 7] ...      # PEER_DIR overrides ../shared/peer
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=target/peer-venv
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import numpy, scipy, numba, mpmath" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q numpy scipy numba mpmath
fi
[ -x target/release/boresim ] || cargo build --release --locked --bin boresim
exec python3 benches/peer/compare.py --python "$venv/bin/python" --peer "${PEER_DIR:-../shared/peer}" "$@"
