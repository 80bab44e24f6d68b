#!/usr/bin/env bash
# One idempotent setup: install the Debian packages of tools/packages.txt,
# then configure and build the host release preset. Safe to run again.
#   tools/setup.sh            # packages + release build
#   tools/setup.sh --no-apt   # build only (packages already there)
set -euo pipefail
cd "$(dirname "$0")/.."

apt=1
[ "${1:-}" = "--no-apt" ] && apt=0

if [ "$apt" = 1 ]; then
  sudo=""
  [ "$(id -u)" = 0 ] || sudo="sudo"
  pkgs=$(grep -Ev '^\s*(#|$)' tools/packages.txt | tr '\n' ' ')
  echo "setup: apt-get update && apt-get install ($(echo $pkgs | wc -w) packages)" >&2
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends $pkgs >/dev/null
fi

echo "setup: configure + build (preset release, -j2)" >&2
cmake --preset release >/dev/null
cmake --build --preset release
