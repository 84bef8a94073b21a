#!/usr/bin/env bash
# Installs the Debian packages the tests need when they are missing:
#   ensure-debian-packages.sh COMMAND PACKAGE [PACKAGE ...]
# does nothing when COMMAND is on the PATH (or is an executable path); otherwise installs the
# packages with apt-get when running as root, and otherwise exits 1 naming the packages.
set -euo pipefail
cmd="$1"; shift
if command -v "$cmd" >/dev/null 2>&1 || [ -x "$cmd" ]; then
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "ridesweep tests: \`$cmd\` is missing; install the Debian packages: sudo apt-get install -y $*" >&2
  exit 1
fi
echo "ridesweep tests: installing $* (for \`$cmd\`)" >&2
export DEBIAN_FRONTEND=noninteractive
# A fresh machine has no package lists yet; update them only when the install needs it.
apt-get install -y --no-install-recommends "$@" >/dev/null 2>&1 || {
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}
command -v "$cmd" >/dev/null 2>&1 || [ -x "$cmd" ] || {
  echo "ridesweep tests: installed $* but \`$cmd\` is still missing" >&2
  exit 1
}
