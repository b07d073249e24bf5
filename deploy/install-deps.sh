#!/usr/bin/env bash
# Installs every build, test and run dependency from Debian bookworm's packages, plus the npm
# packages in package.json. Idempotent and non-interactive; run as root (or with sudo present).
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PACKAGES=(
  build-essential cmake ninja-build pkg-config git ca-certificates curl
  libeigen3-dev libcpp-httplib-dev nlohmann-json3-dev libspdlog-dev libsqlite3-dev sqlite3
  libgtest-dev libgmock-dev libcli11-dev libceres-dev
  # libclang-rt-14-dev: libFuzzer and the sanitizer runtimes of fuzz/ (clang only recommends it).
  clang clang-format clang-tidy libclang-rt-14-dev
  chromium
  slurm-wlm munge jq
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: run as root or install sudo" >&2; exit 1; }
  SUDO="sudo"
fi

# Node.js: keep whatever node/npm the machine has (e.g. NodeSource); else Debian's.
command -v node >/dev/null || APT_PACKAGES+=(nodejs)
command -v npm >/dev/null || APT_PACKAGES+=(npm)

missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi

# npm: playwright-core (browser tests), @redocly/cli (OpenAPI lint), vendored front-end libs.
if [ -f package.json ]; then
  if [ ! -d node_modules ] || [ package-lock.json -nt node_modules ]; then
    echo "install-deps: npm ci" >&2
    if [ -f package-lock.json ]; then npm ci --no-audit --no-fund --loglevel=error >&2
    else npm install --no-audit --no-fund --loglevel=error >&2; fi
    touch node_modules
  fi
fi
