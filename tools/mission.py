#!/usr/bin/env python3
"""`make mission`: one headless mission (simulator + control node + policy + rosbag), then its summary.

    make mission SCENARIO=vineyard_row|scattered POLICY=nearest SEED=N SIGMA=s OUT=dir [GPS_NOISE=m] [APPEARANCE=p]
                 [UNET=small|thesis64|file]

A mission always ends with OUT/summary.json: when a node dies, the simulator stalls or the wall-clock timeout
passes before the policy node wrote it, the summary is made from its last progress (OUT/progress.json: the targets
reached so far) with success false, done_reason ``node_died:<node>`` or ``timeout``, and ``fault``: what the log
says (the node's exit code or signal and its last fatal message). The exit code is 0 only for a successful mission
(3 otherwise, 2 for bad arguments).

Before anything starts, the files the mission's nodes load are loaded here once (:func:`preflight`): the parameter
catalogue (config/Iris_param.yaml: every key, every value of the right kind), the U-Net weights (UNET) and, for the
agent policies (rl, dqn_thesis, dqn_thesis_ros), the agent. An unusable one ends the mission at once, no node
started, with done_reason ``bad_input:params``, ``bad_input:unet_weights`` or ``bad_input:agent`` and ``fault``
naming the file and what is wrong with it.

Arguments are checked before anything starts. SEED is a world seed: 10000 and up are the evaluation worlds, which
no data set has used (uav_common.seeds); a seed of a segmentation scene the shipped U-Net was trained or validated
on is refused (its figures would not be results), and one below 10000 runs as a development seed. Writes
OUT/summary.json and OUT/mission.bag (and OUT/plots when drone_ml_main.results.plots is available), and prints the
summary as a short table.
"""
from __future__ import annotations

import argparse
import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import List, Optional, Sequence, Tuple

from drone_ml_main import protocol
from drone_ml_main.atomic_io import atomic_write_json
from drone_ml_main.launcher import RosLaunch, wait_for_master_topic
from drone_ml_main.names import resolve_in
from uav_common import seeds
from uav_sim_bridge.world.appearance import APPEARANCES


SCENARIOS = ("vineyard_row", "scattered")
AGENT_POLICIES = ("rl", "dqn_thesis", "dqn_thesis_ros")  # drone_ml_main.rl.policies.AGENT_POLICIES (test_mission)
POLICIES = ("nearest", "optimal") + AGENT_POLICIES + ("waypoint",)
NODE_DIED = "node_died"  # done_reason node_died:<node>: roslaunch saw a required node die
BAD_INPUT = "bad_input"  # done_reason bad_input:<file>: a file the nodes would load is unusable (nothing started)


def parse(argv: Optional[List[str]] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="vineyard_row")
    parser.add_argument("--policy", default="nearest")
    parser.add_argument("--seed", type=int, default=seeds.EVALUATION.start,
                        help="world seed (default %(default)s: the first evaluation world)")
    parser.add_argument("--appearance", default="default", help=f"one of: {', '.join(APPEARANCES)}")
    parser.add_argument("--unet", default="small",
                        help="the control node's U-Net: small (default), thesis64 (the thesis's 64 feature maps) or a "
                             "checkpoint file")
    parser.add_argument("--sigma", type=float, default=0.0, help="m, position noise (thesis 6.2.1)")
    parser.add_argument("--gps-noise", type=float, default=0.0, help="m, GPS noise the FCU believes")
    parser.add_argument("--out", default="runs/mission")
    parser.add_argument("--no-plots", action="store_true")
    parser.add_argument("--rviz", action="store_true", help="rviz on a virtual display, screenshots in OUT/rviz")
    parser.add_argument("--record-images", action="store_true",
                        help="the bag also holds the frontal image, the U-Net mask and the contour image")
    parser.add_argument("--timeout", type=float, default=1500.0, help="s wall for the whole mission")
    parser.add_argument("--thesis-mode", action="store_true",
                        help="the thesis's algorithms exactly (every switch of drone_ml_main.thesis_mode off)")
    parser.add_argument("--lockstep-pipeline", action="store_true",
                        help="pipelined lockstep: each frame's setpoint applies one gated frame later, for speed "
                             "(uav_sim_bridge.lockstep; the summary's lockstep_pipeline says so)")
    parser.add_argument("--switches", default="",
                        help="single switches on top, name=value,... e.g. row_max_gaps=0,far_yaw=pid_state")
    parser.add_argument("--launch-arg", action="append", default=[], metavar="NAME:=VALUE",
                        help="one more argument for the mission's launch file (repeatable), e.g. sim_prefix:=...")
    parser.add_argument("--isolated", action="store_true",
                        help="for missions run side by side: ROS_HOME under OUT, no MAVLink links (no shared ports)")
    args = parser.parse_args(argv)
    args.unet = unet_arg(args.unet)
    errors = []
    if args.scenario not in SCENARIOS:
        errors.append(f"unknown SCENARIO '{args.scenario}' (use one of: {', '.join(SCENARIOS)})")
    if args.policy not in POLICIES:
        errors.append(f"unknown POLICY '{args.policy}' (use one of: {', '.join(POLICIES)})")
    if args.record_images and args.policy == "waypoint":
        errors.append("--record-images needs the control node (its U-Net images): not with POLICY=waypoint")
    if args.lockstep_pipeline and args.policy == "waypoint":
        errors.append("--lockstep-pipeline needs the lockstep camera frames of the control node: not with "
                      "POLICY=waypoint")
    if args.sigma < 0:
        errors.append(f"SIGMA must be >= 0 m, got {args.sigma}")
    if args.gps_noise < 0:
        errors.append(f"GPS_NOISE must be >= 0 m, got {args.gps_noise}")
    if args.seed < 0:
        errors.append(f"SEED must be >= 0, got {args.seed}")
    elif args.seed in seeds.SEGMENTATION:
        errors.append(f"SEED {args.seed} is a segmentation data-set scene (the U-Net may have been trained on it); "
                      f"use an evaluation seed, {seeds.EVALUATION.start} and up")
    try:
        args.switch_values = parse_switches(args.switches)
    except ValueError as exc:
        errors.append(f"SWITCHES: {exc}")
    errors += [f"--launch-arg {a!r} is not NAME:=VALUE" for a in args.launch_arg if ":=" not in a[1:]]
    if args.appearance not in APPEARANCES:
        errors.append(f"unknown APPEARANCE '{args.appearance}' (use one of: {', '.join(APPEARANCES)})")
    if errors:
        parser.exit(2, "mission: " + "\n mission: ".join(errors) + "\n")
    return args


def unet_arg(unet: str) -> str:
    """A launch file's ``unet:=`` value: a shipped name as it is, a file as an absolute path (the nodes start in
    their ROS_HOME, not in the caller's folder)."""
    return str(Path(unet).resolve()) if Path(unet).suffix or "/" in unet else unet


def parse_switches(text: str) -> dict:
    """``name=value,...`` into the switches dict (values typed as the switch's default; ValueError when wrong)."""
    from drone_ml_main import thesis_mode

    values = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, sep, raw = item.partition("=")
        if not sep or name not in thesis_mode.BY_NAME:
            raise ValueError(f"{item!r}: expected name=value with a name of {', '.join(thesis_mode.BY_NAME)}")
        values[name] = thesis_mode.parse_value(name, raw)
    thesis_mode.effective(False, values)  # checks the types once more
    return values


def run_mission(args: argparse.Namespace) -> Optional[dict]:
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("summary.json", "mission.bag", "progress.json"):
        (out / stale).unlink(missing_ok=True)
    started = time.monotonic()
    refused = preflight(args)
    if refused:
        for _, message in refused:
            print(f"mission: refused before the start: {message}", file=sys.stderr)
        write_fault_summary(out, args, refused[0][0], "; ".join(message for _, message in refused))
    else:
        started = time.monotonic()  # the mission's wall time, without the checks
        timed_out = fly(args, out)
        if not (out / "summary.json").exists():
            fault = fault_reason(out / "launch.log", timed_out)
            detail = fault_detail(out / "launch.log", fault)
            print(f"mission: the mission ended without its summary ({fault}{': ' + detail if detail else ''}); "
                  f"see {out / 'launch.log'}", file=sys.stderr)
            write_fault_summary(out, args, fault, detail)
    wall = time.monotonic() - started
    summary = json.loads((out / "summary.json").read_text())
    summary["wall_time_total_s"] = round(wall, 1)
    return summary


def preflight(args: argparse.Namespace) -> List[Tuple[str, str]]:
    """(done_reason, one-line message) for each file the mission's nodes would load that is unusable: the parameter
    catalogue the launch file loads (drone_ml_main.params.check_catalogue), the U-Net weights of the control node
    and the agent of an agent policy (rl, dqn_thesis, dqn_thesis_ros), each loaded as the node loads it. [] when
    all of them load."""
    from drone_ml_main import params

    problems = []
    try:
        params.check_catalogue(params.load_params())
    except (ValueError, OSError) as exc:
        problems.append((f"{BAD_INPUT}:params", str(exc)))
    if args.policy == "waypoint":  # the GPS-only baseline runs no camera, no U-Net and no agent
        return problems
    from drone_ml_main.segmentation import unet

    try:
        unet.load_checkpoint(args.unet)
    except (ValueError, OSError) as exc:
        problems.append((f"{BAD_INPUT}:unet_weights", str(exc)))
    if args.policy in AGENT_POLICIES:
        from drone_ml_main.rl import policies

        try:
            policies.load_agent(args.policy)
        except Exception as exc:  # an agent zip is unpickled: whatever it raises, the policy node would die of it
            text = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            where = str(policies.agent_path(args.policy))
            problems.append((f"{BAD_INPUT}:agent", text if where in text else f"agent {where}: "
                             f"{type(exc).__name__}: {text}"))
    return problems


def launch_ns(launch_args: Sequence[str]) -> str:
    """The namespace mission.launch puts the mission in: its ``ns`` argument (the last one given), "" the root."""
    values = [a.split(":=", 1)[1] for a in launch_args if a.startswith("ns:=")]
    return values[-1].strip("/") if values else ""


def fly(args: argparse.Namespace, out: Path) -> bool:
    """Run the mission's roslaunch until it ends (the policy node wrote the summary, or a required node died);
    True when it was stopped at the wall-clock timeout."""
    timed_out = False
    launch_file = "waypoint_mission.launch" if args.policy == "waypoint" else "mission.launch"
    launch_args = ["drone_ml_main", launch_file, f"scenario:={args.scenario}", f"seed:={args.seed}",
                   f"sigma:={args.sigma}", f"gps_noise:={args.gps_noise}", f"out:={out}",
                   f"appearance:={args.appearance}"]
    if args.policy != "waypoint":
        launch_args += [f"policy:={args.policy}", f"thesis_mode:={str(args.thesis_mode).lower()}",
                        f"switches:={json.dumps(args.switch_values)}",
                        f"record_images:={str(args.record_images).lower()}", f"unet:={args.unet}"]
    if args.lockstep_pipeline:
        launch_args.append("lockstep_pipeline:=true")
    launch_args += args.launch_arg
    if args.isolated:
        launch_args.append("mavlink:=false")
    # isolated: each run its own ROS_HOME (logs, roslaunch's run id files); the master port is its own anyway
    launch = RosLaunch(launch_args, log_path=out / "launch.log", ros_home=out / "ros_home" if args.isolated else None)
    with launch:
        (out / "ros_master_uri").write_text(launch.env["ROS_MASTER_URI"] + "\n")  # for `make rviz MASTER=...`
        capture = None
        try:
            ns = launch_ns(args.launch_arg)
            if args.rviz and args.policy != "waypoint" and wait_for_master_topic(
                    launch.env, resolve_in(protocol.DEBUG_TOPIC, ns), 120.0):
                from drone_ml_main.results.rviz_capture import RvizCapture

                try:  # its own Xvfb without DISPLAY; rviz in the mission's namespace
                    capture = RvizCapture(out / "rviz", launch.env, ns=ns).start()
                    capture.start_periodic(interval=4.0, max_shots=30)
                except (RuntimeError, FileNotFoundError) as exc:
                    print(f"mission: no rviz screenshots ({exc})", file=sys.stderr)
                    capture = None
            launch.process.wait(timeout=args.timeout)
        except subprocess.TimeoutExpired:
            timed_out = True
            print(f"mission: no result within {args.timeout:.0f} s; see {out / 'launch.log'}", file=sys.stderr)
        finally:
            if capture is not None:
                capture.stop()
                best = capture.best_shot()
                if best is not None:
                    print(f"mission: rviz screenshot with the camera and the mask: {best}")
    return timed_out


_DIED = re.compile(r"REQUIRED process \[([A-Za-z0-9_]+)-\d+\] has died")
_EXIT_CODE = re.compile(r"process has died \[pid \d+, exit code (-?\d+)")
_ESCAPES = re.compile(r"\x1b\[[0-9;]*[A-Za-z]|\x1b\][^\x07]*\x07")  # the colours and window title roslaunch writes
_FATAL = re.compile(r"^\[FATAL\] \[[^\]]*\]: (.+)$")  # rospy.logfatal as it reaches the screen
_RAISED = re.compile(r"^[A-Za-z_][\w.]*(?:Error|Exception): .+$")  # the last line of a traceback
_TRACEBACK_LINES = 60  # a dying node's traceback is printed just before roslaunch reports its death
_LAUNCH_ERROR = re.compile(r"(?:RLException|^roslaunch: error): (.+)$")  # a launch roslaunch could not start


def fault_reason(launch_log: Path, timed_out: bool) -> str:
    """Why a mission ended without its summary: the required node roslaunch saw die, else timeout / unknown."""
    text = launch_log.read_text(errors="replace") if launch_log.exists() else ""
    died = _DIED.search(_ESCAPES.sub("", text))
    if died:
        return f"{NODE_DIED}:{died.group(1)}"
    return "timeout" if timed_out else "ended_without_summary"


def fault_detail(launch_log: Path, reason: str) -> Optional[str]:
    """What launch.log says about a fault, in one line: for ``node_died:<node>`` the node's exit code (or signal)
    and its last fatal message (else the last exception printed before it died); roslaunch's own error when it
    could not start the mission; None when the log says nothing more."""
    text = launch_log.read_text(errors="replace") if launch_log.exists() else ""
    lines = [_ESCAPES.sub("", line).strip() for line in text.splitlines()]
    if reason.startswith(NODE_DIED + ":"):
        return _death(lines, reason.partition(":")[2])
    for i, line in enumerate(lines):
        refused = _LAUNCH_ERROR.search(line)
        if refused:
            said = refused.group(1)
            follow = lines[i + 1] if said.endswith(":") and i + 1 < len(lines) else ""
            return f"roslaunch: {said} {follow}".strip()
    return None


def _death(lines: List[str], node: str) -> Optional[str]:
    """'<node> exited with code N: <its last words>' from the lines of launch.log."""
    at = next((i for i, line in enumerate(lines) if (m := _DIED.search(line)) and m.group(1) == node), None)
    if at is None:
        return None
    code = next((int(m.group(1)) for line in lines[at:at + 3] if (m := _EXIT_CODE.search(line))), None)
    if code is None:
        how = "died"
    elif code < 0 and -code in signal.valid_signals():
        how = f"was killed by {signal.Signals(-code).name}"
    else:
        how = f"exited with code {code}"
    fatal = [m.group(1) for line in lines[:at] if (m := _FATAL.match(line)) and m.group(1).startswith(f"{node}:")]
    # a Python traceback ends in exit code 1; a node killed by a signal said nothing, whatever others printed
    raised = [line for line in lines[max(0, at - _TRACEBACK_LINES):at] if _RAISED.match(line)] if code == 1 else []
    said = fatal[-1][len(node) + 1:].strip() if fatal else (raised[-1] if raised else "")
    return f"{node} {how}: {said}" if said else f"{node} {how}"


def write_fault_summary(out: Path, args: argparse.Namespace, reason: str, fault: Optional[str] = None) -> None:
    """OUT/summary.json after a fault: the policy node's last progress (targets reached so far) or the bare run,
    success false, ``done_reason`` the fault, ``fault`` what is known about it (when anything is); written
    atomically."""
    progress = out / "progress.json"
    summary = json.loads(progress.read_text()) if progress.exists() else {
        "scenario": args.scenario, "policy": args.policy, "seed": args.seed, "appearance": args.appearance,
        "noise_sigma": args.sigma, "gps_noise_sigma": args.gps_noise, "unet": args.unet, "targets_reached": 0,
        "per_target": [],
        "mission_time_s": None, "localization_error_m": {"mean": None, "max": None}, "real_time_factor": None,
        "lockstep_wall": None, "cpu_ms_per_sim_s": None, "revisits": 0, "fallbacks": {}}
    summary.update(success=False, done_reason=reason)
    if fault:
        summary["fault"] = fault
    atomic_write_json(out / "summary.json", summary, indent=1)


def run_isolated(argv: List[str]) -> Optional[dict]:
    """One mission for a run pool (tools/run_pool.py): its own ROS_HOME, no MAVLink ports; its summary."""
    args = parse(list(argv) + ["--isolated"])
    summary = run_mission(args)
    local = Path(args.out) / "summary.json"
    if summary is not None and not local.exists():  # ran on another machine: keep a copy here
        atomic_write_json(local, summary, indent=1)
    return summary


def print_summary(s: dict, out: str) -> None:
    loc = s["localization_error_m"]
    print(f"\nMission {s['scenario']} seed {s['seed']} policy {s['policy']} sigma {s['noise_sigma']} m:")
    print(f"  success {s['success']} ({s.get('done_reason')})  reached {s['targets_reached']}/5  "
          f"revisits {s['revisits']}  "
          f"mission time {s['mission_time_s']} s  localization error mean {loc['mean']} m max {loc['max']} m  "
          f"rtf {s['real_time_factor']}")
    print(f"  {'target':6s} {'true (x, y)':>16s} {'estimated':>16s} {'reached at':>10s} {'reach err':>9s}")
    for i, t in enumerate(s["per_target"]):
        tx, ty = t["true_xy"]
        ex, ey = t["estimated_xy"]
        at = "-" if t["reached_at_s"] is None else f"{t['reached_at_s']:.1f} s"
        err = "-" if t["reach_error_m"] is None else f"{t['reach_error_m']:.3f} m"
        print(f"  {i:<6d} ({tx:6.2f}, {ty:6.2f}) ({ex:6.2f}, {ey:6.2f}) {at:>10s} {err:>9s}")
    if s.get("cpu_ms_per_sim_s"):
        shares = ", ".join(f"{name} {ms}" for name, ms in s["cpu_ms_per_sim_s"].items())
        print(f"  CPU ms per simulated second: {shares}")
    print(f"  files in {out}")


def main(argv: Optional[List[str]] = None) -> int:
    args = parse(argv)
    summary = run_mission(args)
    if summary is None:
        return 1
    bag = Path(args.out) / "mission.bag"
    if not args.no_plots and bag.exists():
        try:
            from drone_ml_main.results import plots

            plots.main([str(bag), "--out", str(Path(args.out) / "plots")])
        except Exception as exc:  # a fault's bag may lack what a figure needs: the summary still stands
            print(f"mission: no plots ({type(exc).__name__}: {exc})", file=sys.stderr)
    print_summary(summary, str(Path(args.out).resolve()))
    return 0 if summary["success"] else 3


if __name__ == "__main__":
    sys.exit(main())
