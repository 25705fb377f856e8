#!/usr/bin/env bash
# The README's main-job command: install what is needed, build, and run `fluidbed demo` on the
# embedded default case (simulate → render → track → θ → compare) into runs/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
[ -f "$HOME/.cargo/env" ] && . "$HOME/.cargo/env"
cargo build --release
time ./target/release/fluidbed demo --out runs/demo --force "$@"
