#!/bin/sh
# Installs what the build, the tests and the programs need on a fresh Debian 12
# machine (run as root from the top of the tree): the Debian packages, then the
# pinned Python packages from PyPI into build/venv. What each package is for:
# docs/setup.md. Idempotent: a second run installs nothing new.
set -eu
cd "$(dirname "$0")/.."
apt-get update
DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
  cmake ninja-build g++ make pkg-config \
  libeigen3-dev libgtest-dev libbenchmark-dev nlohmann-json3-dev libcli11-dev libfmt-dev \
  python3-venv \
  libgpiod-dev libfuse3-dev can-utils stress-ng \
  gcc-arm-none-eabi binutils-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm \
  qemu-system-x86 busybox-static cpio kmod xz-utils \
  clang libclang-rt-14-dev \
  slurm-wlm munge
/usr/bin/python3 -m venv build/venv
build/venv/bin/pip install -r host_tools/python/requirements.txt
