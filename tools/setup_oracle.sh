#!/usr/bin/env bash
# Install what the tests' OpenSubdiv oracle needs (tests/oracle/): a C++ compiler and
# Debian's OpenSubdiv 3.5 (libosd-dev).  The add-on itself is numpy only and needs neither;
# the tests compile tests/oracle/osd_limit.cpp on first use into a cache folder under
# /tmp (keyed by the source's hash) and fail, never skip, when this was not run.
#
#   bash tools/setup_oracle.sh        (as root, or with sudo available)
set -euo pipefail
if [ -f /usr/include/opensubdiv/far/primvarRefiner.h ] && command -v g++ >/dev/null; then
    exit 0  # already there
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; fi
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq libosd-dev g++
