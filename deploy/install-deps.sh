#!/usr/bin/env bash
# Installs the Debian packages ATENA builds and runs with. Idempotent: when everything is present it
# only checks (dpkg) and exits; apt-get update runs only when something must be installed.
set -euo pipefail

PACKAGES=(
  build-essential cmake
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libeigen3-dev libprotobuf-dev protobuf-compiler
  libspdlog-dev libncurses-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libcli11-dev
  tmux iproute2
  openssl  # deploy/security/make-pki.sh: the DDS-Security CA, identities and signed documents
  iptables libnetfilter-queue-dev  # deploy/loss-test.sh: netem-nfq, the userspace loss/delay stand-in
  gnuplot-nox  # atena-bench --plots: PNG charts (its png/pngcairo terminals)
  libhdf5-dev  # --features FILE.h5: per-view image features in the layout VLN code writes
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
