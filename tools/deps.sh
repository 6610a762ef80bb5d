#!/usr/bin/env bash
# deps.sh PKG...: installs the Debian packages that are missing. As root it runs
# 'apt-get update' once (before the first install) and 'apt-get install'; otherwise it prints
# the one command to run. Exits non-zero when packages are missing and cannot be installed.
set -u
missing=()
for p in "$@"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -ne 0 ]; then
  echo "waterlight: missing Debian packages: ${missing[*]}" >&2
  echo "run: sudo apt-get update && sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
echo "waterlight: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq || { echo "waterlight: apt-get update failed" >&2; exit 1; }
apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2 ||
  { echo "waterlight: apt-get install ${missing[*]} failed" >&2; exit 1; }
