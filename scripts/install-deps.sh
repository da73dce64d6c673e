#!/usr/bin/env bash
# Installs the Debian packages mdcd needs to build and test. Idempotent; skips apt-get when
# everything is present already. Run as root (or with sudo available).
#   scripts/install-deps.sh          build + test dependencies
#   scripts/install-deps.sh --torch  also python3-torch (only to regenerate test fixtures)
set -euo pipefail

# build: compilers, CMake, the four libraries (and the libuv glue of libwebsockets), zlib
#        (the .npz reader)
# tests: chromium + node (browser end-to-end), nginx (scale-out), systemd (unit checks),
#        dpkg-dev + file + lintian (CPack .deb and its lint), strace (unit syscall check), python3-yaml (k8s
#        manifest check), openssl (TLS test certificates), python3-numpy (the Human3.6M
#        converter), libxml2-utils (xmllint: the IMU plot is well-formed), npm (the two
#        node_modules below), blender (tests/cli/rig_blender.sh opens mdc's rig output),
#        prometheus (promtool: tests/cli/prometheus.sh checks and unit-tests deploy/prometheus/
#        and lints /metrics)
# Every part a test leaves out for a missing tool is a package here, so CI's run has no skip
# that this step could have avoided (scripts/test.sh lists what was skipped).
pkgs=(build-essential cmake pkg-config clang
      libopenblas-dev libuv1-dev libwebsockets-dev libwebsockets-evlib-uv libcjson-dev zlib1g-dev
      libsystemd-dev python3 python3-numpy
      chromium nodejs nginx systemd dpkg-dev lintian strace python3-yaml file openssl
      libxml2-utils blender prometheus)
# npm: Debian's nodejs comes without it; a nodejs that bundles its own npm conflicts with
# Debian's npm package, so it is asked for only when no npm is there.
command -v npm >/dev/null || pkgs+=(npm)
if [[ "${1:-}" == "--torch" ]]; then pkgs+=(python3-torch); fi

# Node packages of the browser test (pinned in tests/e2e/package-lock.json) and of the
# JavaScript client's tests (clients/js/package-lock.json: the `ws` package).
npm_deps() {
    if command -v npm >/dev/null && [[ ! -d tests/e2e/node_modules ]]; then
        (cd tests/e2e && npm ci --no-audit --no-fund --loglevel=error) ||
            echo "install-deps: npm ci failed; the browser test will skip"
    fi
    if command -v npm >/dev/null && [[ ! -d clients/js/node_modules ]]; then
        (cd clients/js && npm ci --no-audit --no-fund --loglevel=error) ||
            echo "install-deps: npm ci in clients/js failed; tests/cli/js_client.sh will skip"
    fi
}
cd "$(dirname "$0")/.."
trap npm_deps EXIT

missing=()
for p in "${pkgs[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
    echo "install-deps: all ${#pkgs[@]} packages present"
    exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO=sudo; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
