#!/bin/sh
# Install those of the named Debian packages that are missing: as root with apt-get (first
# without, then with `apt-get update`); otherwise say what to install and exit 3.
#   tools/install-debian-packages.sh PKG...
set -eu

installed() {
  dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q 'install ok installed'
}

missing=""
for p in "$@"; do
  installed "$p" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
  echo "missing Debian packages:$missing" >&2
  echo "  install them as root: apt-get install -y --no-install-recommends$missing" >&2
  exit 3
fi

export DEBIAN_FRONTEND=noninteractive
# shellcheck disable=SC2086 # word splitting of the package list is intended
if ! apt-get install -y --no-install-recommends $missing; then
  apt-get update
  apt-get install -y --no-install-recommends $missing
fi
