#!/usr/bin/env bash
# Run a command on a virtual display exported over VNC, with a password: docker/with_vnc.sh make demo
#
# The password is $VNC_PASSWORD, else one generated here and printed (VNC uses its first 8 characters). x11vnc
# listens on the container's own interface, which `docker run -p 127.0.0.1:5900:5900` publishes on the host's
# loopback only (x11vnc's -localhost would make it unreachable through Docker's port mapping); see docker/README.md.
set -euo pipefail

display="${VNC_DISPLAY:-:99}"
port="${VNC_PORT:-5900}"
password="${VNC_PASSWORD:-}"
if [ -z "$password" ]; then
  password="$(tr -dc 'A-Za-z0-9' </dev/urandom | head -c 8 || true)"
  echo "with_vnc: VNC password (generated): $password"
fi
auth="$(mktemp -d)/passwd"
x11vnc -storepasswd "$password" "$auth" >/dev/null 2>&1  # kept out of argv of the long-running process (ps)
unset VNC_PASSWORD password

Xvfb "$display" -screen 0 1600x1000x24 -nolisten tcp &
xvfb_pid=$!
for _ in $(seq 100); do [ -S "/tmp/.X11-unix/X${display#:}" ] && break; sleep 0.1; done  # Xvfb is up
x11vnc -display "$display" -rfbport "$port" -rfbauth "$auth" -forever -shared -quiet &
vnc_pid=$!
trap 'kill "$vnc_pid" "$xvfb_pid" 2>/dev/null || true; rm -rf "$(dirname "$auth")"' EXIT
export DISPLAY="$display"
echo "with_vnc: display $display on VNC port $port; connect from the host with: vncviewer localhost:$port"
"$@"
