#!/usr/bin/env bash
# Whether this machine is the system tools/setup.sh supports: Debian 12 (bookworm), built on Debian's own ROS 1
# packages (tools/debian-packages.txt: ros-noetic from Debian's archive, which no other release carries as such).
#   tools/check_os.sh [OS_RELEASE]   the os-release file to read (default /etc/os-release)
# Exit 0 on Debian 12; elsewhere 1, saying what is supported and how to run in the Docker image instead.
# AGRI_UAV_ALLOW_OS=1 goes on anyway (exit 0, with a warning): an unsupported system, at the user's own risk.
set -euo pipefail
os_release="${1:-/etc/os-release}"

# One field of the os-release file, its quotes removed. The file is read, not sourced: it is shell syntax, but
# nothing in it should run.
field() {
  [ -r "$os_release" ] || return 0
  sed -n "s/^$1=//p" "$os_release" | head -n 1 | sed -e 's/^"\(.*\)"$/\1/' -e "s/^'\(.*\)'\$/\1/"
}

id="$(field ID)"
version_id="$(field VERSION_ID)"
if [ "$id" = "debian" ] && [ "$version_id" = "12" ]; then
  exit 0
fi
name="$(field PRETTY_NAME)"
[ -n "$name" ] || name="${id:-an unknown system} ${version_id}"
[ -r "$os_release" ] || name="an unknown system ($os_release not readable)"
if [ "${AGRI_UAV_ALLOW_OS:-0}" = "1" ]; then
  echo "check_os: AGRI_UAV_ALLOW_OS=1: going on on ${name% }, which is not supported (Debian 12 is)" >&2
  exit 0
fi
cat >&2 <<MSG
check_os: this is ${name% }, not Debian 12 (bookworm).
  tools/setup.sh supports Debian 12 only, with Debian's own ROS 1 (Noetic) packages: tools/debian-packages.txt.
  Elsewhere, use the Docker image, a Debian 12 with the same setup (README, "In Docker"; docker/README.md):
    docker build -f docker/Dockerfile -t agri-uav .
  To try this system anyway: AGRI_UAV_ALLOW_OS=1 tools/setup.sh   (or AGRI_UAV_ALLOW_OS=1 make setup)
MSG
exit 1
