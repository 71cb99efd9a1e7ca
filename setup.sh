#!/usr/bin/env bash
# One-time set-up on a fresh Debian machine: the C toolchain pieces SUNDIALS needs (cmake,
# libclang for bindgen) and Chromium for the report test. Safe to run again.
set -euo pipefail
packages="cmake libclang1-14 libclang-common-14-dev chromium"
missing=""
for p in $packages; do
  dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"
done
if [ -n "$missing" ]; then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq $missing
fi
command -v cargo >/dev/null || { echo "circuitc needs Rust (https://rustup.rs)"; exit 1; }
