#!/bin/sh
# Make sure the Debian packages for the board build and its emulator are installed.
# As root: installs the missing ones (first without, then with `apt-get update`).
# Not root and something missing: says what to install and exits 3.
set -eu
PKGS="gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm"

if ! command -v dpkg-query >/dev/null 2>&1; then
  # Not Debian: check the tools themselves and leave the installing to the user.
  missing=""
  for tool in arm-none-eabi-gcc arm-none-eabi-g++ qemu-system-arm; do
    command -v "$tool" >/dev/null 2>&1 || missing="$missing $tool"
  done
  if [ -n "$missing" ]; then
    echo "ensure-board-deps.sh: missing tools:$missing (Debian packages: $PKGS)" >&2
    exit 3
  fi
  exit 0
fi

# shellcheck disable=SC2086 # word splitting of the package list is intended
exec "$(dirname "$0")/install-debian-packages.sh" $PKGS
