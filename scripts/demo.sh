#!/usr/bin/env bash
# The README's main-job command: install what is needed, build, and run the main job on the
# embedded default case (until `fluidbed demo` exists: a dry settling run of it).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
[ -f "$HOME/.cargo/env" ] && . "$HOME/.cargo/env"
cargo build --release
./target/release/fluidbed simulate data/cases/default.toml --set fluid.enabled=false \
  --set time.end_s=0.5 --out runs/settle --force "$@"
