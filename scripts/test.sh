#!/usr/bin/env bash
# The test command (README, and CI through .ci/run): installs what the tests need on a fresh
# Debian/Ubuntu machine, checks the formatting (`cargo fmt --check`) and the lints
# (`cargo clippy --all-targets -- -D warnings`, the `[lints]` table of Cargo.toml), then runs
# `cargo test --release`, then builds the Python package (python/, with pip and maturin, into a
# virtual environment under target/) and runs its pytest suite against the binary the Rust
# tests built. Any unformatted line or lint warning fails it before the tests. The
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
cargo fmt --all --check
echo "test: cargo clippy --all-targets -- -D warnings (the engine and the Python extension)"
cargo clippy --workspace --all-targets --quiet -- -D warnings

cargo test --release "$@"

# The Python package: `pip install ./python` (maturin builds the extension against the same
# target/ folder, so the engine's compiled dependencies are reused), then pytest. CPython's venv
# module comes with python.org and pyenv builds; Debian's python3 needs python3-venv.
echo "test: the Python package (pip install ./python, pytest)"
venv=target/python-venv
if [ ! -x "$venv/bin/python" ]; then
  if ! python3 -m venv "$venv" 2>/dev/null; then
    SUDO=""
    if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq python3-venv >/dev/null
    rm -rf "$venv"
    python3 -m venv "$venv"
  fi
fi
"$venv/bin/pip" install -q --disable-pip-version-check "numpy>=1.21" "pandas>=1.3" "pytest>=7"
"$venv/bin/pip" install -q --disable-pip-version-check ./python
# From python/tests: the installed package is imported, not the source folder.
(cd python/tests && FLEXSWEEP_BIN="$PWD/../../target/release/flexsweep" "../../$venv/bin/python" -m pytest -q -p no:cacheprovider .)
