#!/usr/bin/env bash
# Installs the Debian 12 packages legtrack needs, only when some are missing.
# Used by `make demo` and `make test`. A no-op check takes about a second.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config ccache lld
  libeigen3-dev libceres-dev libopencv-dev libapriltag-dev libpcl-dev libflann-dev
  libyaml-cpp-dev libcli11-dev libssl-dev libgtest-dev libgmock-dev libbenchmark-dev libpugixml-dev libtomlplusplus-dev zlib1g-dev libtbb-dev
  python3-numpy python3-sklearn python3-yaml python3-matplotlib python3-pil chromium snakemake
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install-deps: installing ${#missing[@]} missing package(s): ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  SUDO=sudo
else
  SUDO=
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
