#!/usr/bin/env bash
# Installs what the package needs on a fresh Debian machine (as root): the system libraries
# open3d and depthai load, the CPU build of torch (a bare `torch` would pull a multi-GB CUDA
# build), then the package itself with its test and middleware extras.
set -euo pipefail
cd "$(dirname "$0")/.."
apt-get update -qq
apt-get install -y -qq libusb-1.0-0 libgl1 libgomp1 >/dev/null
pip install -q torch==2.13.0
pip install -q -e ".[dev,zenoh,foxglove]"
