#!/usr/bin/env bash
# The test command (README, and CI through .ci/run): installs what the tests need on a fresh
# Debian/Ubuntu machine, checks the formatting (`cargo fmt --check`) and the lints
# (`cargo clippy --all-targets -- -D warnings`, the `[lints]` table of Cargo.toml), then runs
# `cargo test --release`. Any unformatted line or lint warning fails it before the tests. The
# GPU tests run on Mesa's lavapipe (a real Vulkan device on the CPU) when no other Vulkan driver is
# present; they fail without an adapter. With FLEXSWEEP_SKIP_GPU_TESTS=1 set explicitly, build.rs
# sets cfg(skip_gpu_tests) and the GPU tests are ignored instead (cargo test lists them as
# ignored); CI never sets it.
set -euo pipefail
cd "$(dirname "$0")/.."

have_icd() {
  ls /usr/share/vulkan/icd.d/*.json >/dev/null 2>&1 || ls /etc/vulkan/icd.d/*.json >/dev/null 2>&1
}
# (no grep -q: with pipefail, an early exit would SIGPIPE ldconfig and read as failure)
if ! have_icd || ! ldconfig -p | grep 'libvulkan.so.1' >/dev/null; then
  echo "test: installing the Vulkan loader and Mesa's software Vulkan device (lavapipe)"
  SUDO=""
  if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq libvulkan1 mesa-vulkan-drivers >/dev/null
fi
# The HTML report's test (tests/report.rs) loads the page in headless Chromium; it fails without
# one. With FLEXSWEEP_SKIP_BROWSER_TESTS=1 set explicitly, build.rs sets cfg(skip_browser_tests)
# and those tests are ignored instead; CI never sets it.
have_chromium() {
  command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || command -v google-chrome >/dev/null 2>&1
}
if ! have_chromium; then
  echo "test: installing Chromium (headless, for the HTML report's test)"
  SUDO=""
  if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq chromium >/dev/null
fi
# lavapipe's window-system layer complains when this is unset; compute does not need it.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"

# rustfmt and clippy come with rustup's default profile, not its minimal one.
for component in rustfmt clippy; do
  subcommand="${component/rustfmt/fmt}"
  if ! cargo "$subcommand" --version >/dev/null 2>&1; then
    echo "test: installing the $component component"
    rustup component add "$component"
  fi
done
echo "test: cargo fmt --check"
cargo fmt --check
echo "test: cargo clippy --all-targets -- -D warnings"
cargo clippy --all-targets --quiet -- -D warnings

cargo test --release "$@"
