#!/usr/bin/env bash
# Installs what fluidbed needs on a fresh Debian machine (run as root): the C/C++ toolchain,
# OpenCV with clang for the `opencv` crate's bindings, and a Rust toolchain if none is there.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
apt-get update
apt-get install -y --no-install-recommends \
  build-essential pkg-config ca-certificates curl git \
  libopencv-dev clang libclang-dev
if ! command -v cargo >/dev/null 2>&1 && [ ! -x "$HOME/.cargo/bin/cargo" ]; then
  # Debian 12's own cargo (1.65) is too old for the dependencies: use rustup's stable.
  curl -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal -c rustfmt,clippy
fi
