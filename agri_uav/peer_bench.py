"""``agri-uav bench peer`` (``make bench-peer``): the bridge's real-time factor beside a peer's, in one run.

The peer is PyFlyt 0.29 (pybullet too): one quadx on PyFlyt's flat plane, position control to a 3 m hover, one
camera of the frontal camera's size (112 x 168 px, height 168) at its 10 Hz, rendered by pybullet's TinyRenderer as
the bridge's is; it simulates ``--peer-sim-seconds`` and the figure is simulated seconds per wall second. PyFlyt has
no PX4-like flight stack, no MAVLink, no ROS and a scene of a few triangles, so the ratio measures what the bridge's
extra work costs, not two equal things.

PyFlyt lives in a venv of its own (``runs/peer-venv``, from requirements-peer.txt, made on first use; no system site
packages), so it never touches the project's venv. The bridge is measured by :func:`agri_uav.sim_rtf.measure`
(headless, rtf:=0, both cameras subscribed) right before the peer, on the same machine in the same run: compare
the two as a ratio, never with a figure from another run. The last stdout line is JSON.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any, Dict, List, Optional

from agri_uav import ROOT

PEER_VENV: Path = ROOT / "runs" / "peer-venv"
PEER_REQUIREMENTS: Path = ROOT / "requirements-peer.txt"
SYSTEM_PYTHON = "/usr/bin/python3"  # Python 3.11 as the project's venv; the pyenv one on PATH is another version

# The peer's run, executed by the peer venv's python: argv = sim seconds, camera width, height, frame rate.
PEER_SCRIPT = textwrap.dedent("""
    import json, sys, time
    import numpy as np
    from PyFlyt.core import Aviary

    seconds, width, height, fps = float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    options = dict(use_camera=True, camera_resolution=(height, width), camera_fps=fps)
    env = Aviary(start_pos=np.array([[0.0, 0.0, 1.0]]), start_orn=np.zeros((1, 3)), drone_type="quadx",
                 render=False, drone_options=options)
    env.set_mode(7)  # quadx mode 7: position x, y, yaw, z
    env.set_setpoint(0, np.array([0.0, 0.0, 0.0, 3.0]))
    steps = int(round(seconds / env.step_period))
    start = time.perf_counter()
    for _ in range(steps):
        env.step()
    wall = time.perf_counter() - start
    z = float(env.state(0)[-1][2])
    env.disconnect()
    print(json.dumps({"sim_s": steps * env.step_period, "wall_s": wall, "rtf": steps * env.step_period / wall,
                      "final_z_m": z, "camera": [width, height, fps]}))
""")


class PeerError(RuntimeError):
    """The peer's venv cannot be made or its run failed; the message says which and how."""


def ensure_peer_venv(venv: Path = PEER_VENV, requirements: Path = PEER_REQUIREMENTS) -> Path:
    """The peer venv's python, the venv made (or remade for changed requirements) first; a stamp file holds the
    requirements' hash so a second call costs nothing.

    :raises PeerError: venv creation or pip failed (the pip output's tail in the message).
    """
    python = venv / "bin" / "python3"
    stamp = venv / f".requirements-{hashlib.sha256(requirements.read_bytes()).hexdigest()[:16]}"
    if python.is_file() and stamp.is_file():
        return python
    steps = ([] if python.is_file() else [[SYSTEM_PYTHON, "-m", "venv", str(venv)]]) + [
        [str(python), "-m", "pip", "install", "--disable-pip-version-check", "-q", "-r", str(requirements)]]
    for command in steps:
        print(f"bench peer: {' '.join(command)}", file=sys.stderr)
        done = subprocess.run(command, capture_output=True, text=True, timeout=1800)
        if done.returncode != 0:
            raise PeerError(f"{' '.join(command)} failed: {(done.stderr or done.stdout)[-1500:]}")
    for old in venv.glob(".requirements-*"):
        old.unlink()
    stamp.touch()
    return python


def measure_peer(python: Path, sim_seconds: float, width: int = 112, height: int = 168,
                 fps: int = 10) -> Dict[str, Any]:
    """The peer's figures (its run's JSON line) for ``sim_seconds`` of simulated time.

    :raises PeerError: the run failed or printed no JSON.
    """
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_PRELOAD")}  # nothing of ROS's
    done = subprocess.run([str(python), "-c", PEER_SCRIPT, str(sim_seconds), str(width), str(height), str(fps)],
                          capture_output=True, text=True, timeout=3600, env=env)
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode != 0 or not lines:
        raise PeerError(f"the PyFlyt run failed (exit {done.returncode}): {done.stderr[-1500:]}")
    return json.loads(lines[-1])


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="wall seconds the bridge is measured for")
    parser.add_argument("--peer-sim-seconds", type=float, default=120.0, help="simulated seconds of the peer")
    parser.add_argument("--no-bridge", action="store_true", help="the peer only")
    parser.add_argument("--out", default="runs/bench_peer.json", help="the JSON report (default: %(default)s)")
    args = parser.parse_args(argv)
    if args.seconds <= 0 or args.peer_sim_seconds <= 0:
        parser.error("--seconds and --peer-sim-seconds must be > 0")
    try:
        python = ensure_peer_venv()
        result: Dict[str, Any] = {"cpus": os.cpu_count()}
        if not args.no_bridge:
            from agri_uav import sim_rtf

            bridge = sim_rtf.measure(args.seconds, lockstep=False, seed=0)
            result["bridge_rtf"] = bridge["rtf_clock"]
            result["bridge_detail"] = bridge
        result["peer"] = measure_peer(python, args.peer_sim_seconds)
    except PeerError as exc:
        print(f"bench peer: {exc}", file=sys.stderr)
        return 1
    result["peer_rtf"] = round(result["peer"]["rtf"], 2)
    if "bridge_rtf" in result and result["bridge_rtf"]:
        result["bridge_over_peer"] = round(result["bridge_rtf"] / result["peer"]["rtf"], 2)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"PyFlyt 0.29 quadx, one {result['peer']['camera'][0]}x{result['peer']['camera'][1]} camera at "
          f"{result['peer']['camera'][2]} Hz, flat plane: {result['peer_rtf']}x real time")
    if "bridge_rtf" in result:
        print(f"bridge alone (both cameras, rtf:=0): {result['bridge_rtf']}x; ratio {result.get('bridge_over_peer')}")
    print(json.dumps({k: v for k, v in result.items() if k != "bridge_detail"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
