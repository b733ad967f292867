#!/usr/bin/env bash
# Idempotent workspace setup: Debian packages -> project venv -> catkin build.
# Each step is skipped when already done, so a second run takes a few seconds.
#   tools/setup.sh          all three steps (make setup)
#   tools/setup.sh --deps   the Debian packages and the venv only: they read tools/debian-packages.txt and
#                           requirements.txt and nothing else, so docker/Dockerfile installs them before it copies the
#                           source (editing a source file then reuses those layers, torch included)
set -euo pipefail
deps_only=0
case "${1:-}" in
  "") ;;
  --deps) deps_only=1 ;;
  *) echo "usage: tools/setup.sh [--deps]   (--deps: Debian packages and venv only, no catkin build)" >&2; exit 2 ;;
esac
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
venv="$root/.venv"
sys_python=/usr/bin/python3

log() { printf '[setup] %s\n' "$*"; }

# 0. The system: Debian 12 with its own ROS packages; elsewhere the Docker image (AGRI_UAV_ALLOW_OS=1 goes on).
bash "$root/tools/check_os.sh" /etc/os-release

# 1. Debian packages (apt-get update only when something is missing).
mapfile -t pkgs < <(grep -vE '^\s*(#|$)' tools/debian-packages.txt)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  log "installing Debian packages: ${missing[*]}"
  sudo_cmd=""; [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y --no-install-recommends "${missing[@]}"
else
  log "Debian packages present"
fi

# 2. The venv: /usr/bin/python3 (the interpreter Debian's ROS is built for), seeing system site-packages.
req_hash="$(sha256sum requirements.txt | cut -c1-16)"
stamp="$venv/.requirements-$req_hash"
if [ ! -x "$venv/bin/python3" ] || [ ! -f "$stamp" ]; then
  log "creating/updating venv in $venv"
  [ -x "$venv/bin/python3" ] || "$sys_python" -m venv --system-site-packages "$venv"
  # torch first and pinned: this version is a local CPU wheel; anything else pulls a multi-GB CUDA build.
  "$venv/bin/pip" install --disable-pip-version-check -q torch==2.13.0
  "$venv/bin/pip" install --disable-pip-version-check -q -r requirements.txt
  "$venv/bin/python3" -c "import numpy, torch, pybullet, cv2, rospy; assert numpy.__version__.startswith('1.'), numpy.__version__"
  rm -f "$venv"/.requirements-*
  touch "$stamp"
else
  log "venv up to date"
fi
if [ "$deps_only" -eq 1 ]; then
  log "done: Debian packages and venv (--deps: no catkin build)"
  exit 0
fi

# 3. catkin build. PYTHON_EXECUTABLE is the venv's python (a /usr/bin/python3 venv): catkin writes it into
#    every node relay, so rosrun/roslaunch/rostest find the venv's packages with no activation step.
# The build runs no ROS program, so it goes without the loopback shim a sourced shell preloads (uav_common's env
# hook, docs/network.md): the build may be rewriting that library, or `make clean` may have removed it, and the
# loader would complain at every compiler and cmake it starts.
if [ -n "${LD_PRELOAD:-}" ]; then
  LD_PRELOAD="$(printf '%s' "$LD_PRELOAD" | tr ': ' '\n\n' | grep -v '/libuav_loopback_bind\.so$' \
    | paste -sd' ' || true)"
  export LD_PRELOAD
fi
# Our interface packages step aside when the real mavros_msgs / gazebo_msgs / geographic_msgs are installed or in
# the workspace (agri_uav/interface_packages.py; AGRI_UAV_INTERFACES=auto|ours|system); a change drops stale builds.
ignores_before="$(ls catkin_ws/src/*/CATKIN_IGNORE 2>/dev/null || true)"
PYTHONPATH="$root" "$sys_python" -m agri_uav.interface_packages --workspace catkin_ws
ignores_after="$(ls catkin_ws/src/*/CATKIN_IGNORE 2>/dev/null || true)"
cd catkin_ws
if [ "$ignores_before" != "$ignores_after" ] && [ -d .catkin_tools ]; then
  log "interface packages changed: removing orphaned build products"
  catkin clean --orphans --yes >/dev/null
fi
want_args="-DPYTHON_EXECUTABLE=$venv/bin/python3 -DCATKIN_ENABLE_TESTING=ON -DCMAKE_BUILD_TYPE=Release"
if [ ! -d .catkin_tools ] || ! catkin config 2>/dev/null | grep -qF -- "-DPYTHON_EXECUTABLE=$venv/bin/python3"; then
  catkin config --init --cmake-args $want_args >/dev/null
fi
log "catkin build"
catkin build --no-status --no-notify --summarize 2>&1 | grep -vE '^\s*$' | tail -n 12
cd "$root"

# 4. The agri-uav command (agri_uav/, pyproject.toml) into the venv, editable: it runs this checkout's files.
if ! "$venv/bin/python3" -c "import sys, agri_uav; sys.exit(str(agri_uav.ROOT) != sys.argv[1])" "$root" 2>/dev/null \
    || [ ! -x "$venv/bin/agri-uav" ]; then
  log "installing the agri-uav command into the venv"
  "$venv/bin/pip" install --disable-pip-version-check -q --no-deps --no-build-isolation -e "$root"
fi
log "done: source $root/catkin_ws/devel/setup.bash; then agri-uav --help"
