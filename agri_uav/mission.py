#!/usr/bin/env python3
"""`make mission`: one headless mission (simulator + control node + policy + rosbag), then its summary.

    make mission SCENARIO=vineyard_row|scattered POLICY=nearest SEED=N SIGMA=s OUT=dir [GPS_NOISE=m] [APPEARANCE=p]
                 [UNET=small|thesis64|file]

A mission always ends with OUT/summary.json: when a node dies, the simulator stalls or the wall-clock timeout
passes before the policy node wrote it, the summary is made from its last progress (OUT/progress.json: the targets
reached so far) with success false, done_reason ``node_died:<node>`` or ``timeout``, and ``fault``: what the log
says (the node's exit code or signal and its last fatal message). The exit code is 0 only for a successful mission
whose record is whole (3 otherwise, 2 for bad arguments).

OUT is checked first (:func:`storage_check`): a folder that cannot be created or written (``storage:unwritable``), or
a filesystem with less free than ``--min-free-mb`` (``storage:low_space``, the numbers in ``fault`` and
``storage``), refuses the mission before anything starts. The default margin holds a long mission's bag (measured
on the golden missions; much more with --record-images) plus what rosbag record keeps free: mission.launch's
``bag_min_space``, which this tool sets to at most the margin, so the recorder never stops recording on a disk the
check let through. After the flight the bag is checked (:func:`check_bag`: it opens with its index, every topic
the recorder was given has messages, its last message is not before the mission's end): ``bag_check`` says how,
and one that fails makes the exit code 3 whatever ``success`` says. A file of OUT that cannot be written
(summary, plots: ENOSPC, a read-only mount) is named in ``storage.write_errors`` and exits 3, never with a
traceback; the summary is printed even where it cannot be saved. These run checks (RUN_CHECK_KEYS, with
``sockets_beyond_loopback``: what the launch bound beyond loopback once its nodes were up) describe the machine and
the run's files, not the flight, so the golden missions leave them out (agri_uav/goldens.py).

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
import errno
import json
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Callable, List, Optional, Sequence, Set, Tuple

from drone_ml_main import launch_events, protocol
from drone_ml_main.atomic_io import atomic_write_bytes, atomic_write_json
from drone_ml_main.launcher import RosLaunch, wait_for_master_topic
from drone_ml_main.names import resolve_in
from drone_ml_main.rl.names import AGENT_POLICIES
from drone_ml_main.segmentation.runtimes import MISSION_RUNTIME, RUNTIMES
from uav_common import seeds
from uav_common.scenarios import SCENARIOS
from uav_sim_bridge.world.appearance import APPEARANCES


POLICIES = ("nearest", "optimal") + AGENT_POLICIES + ("waypoint",)
NODE_DIED = "node_died"  # done_reason node_died:<node>: roslaunch saw a required node die
LAUNCH_EVENTS = "launch_events.jsonl"  # each process that died, by roslaunch's ProcessListener (launch_events)
BAD_INPUT = "bad_input"  # done_reason bad_input:<file>: a file the nodes would load is unusable (nothing started)
STORAGE = "storage"  # done_reason storage:<what>: OUT cannot take the mission's files
EXIT_FAILED = 3  # not a successful mission, or not a whole record of one (exit 2: bad arguments, argparse's)
# The summary's run checks: the machine and this run's files, not the flight (agri_uav/goldens.py RUN_CHECK_KEYS).
RUN_CHECK_KEYS = ("storage", "bag_check", "sockets_beyond_loopback", "renderer")
# what the simulator says it renders its cameras with (its ~renderer_used): "fast", "pybullet", or "pybullet (fast
# unavailable: why)" on a machine that cannot load the compiled renderer (the same pictures, bit for bit)
RENDERER_PARAM = "uav_sim_bridge/renderer_used"
MB = 1024 * 1024  # rosbag record's M of --min-space
# rosbag record stops recording under this much free (mission.launch bag_min_space): what is left for the summary,
# the plots (about 1 MB), launch.log and an isolated run's ROS logs
BAG_MIN_SPACE_MB = 32
BAG_MB_PER_SIM_S = 0.03  # the golden missions' bags with /tf and camera_info: 1.67 MB for 62.7 s of sim time
IMAGE_BAG_MB_PER_SIM_S = 1.3  # with --record-images (docs/make-targets.md, make mission)
# s sim a bag is budgeted for: the episode's time_limit (100 s on the episode clock), the scan before it and its
# rescans, about 150 s in all, with room
MISSION_SIM_S = 400.0
# s sim the bag may end before the mission's last status: its stamps are rounded to the frame (0.05 s)
BAG_END_TOLERANCE_S = 1.0
NODES_UP_WAIT_S = 300.0  # s wall for every node of the launch to register with its master
# the errors of a write that the disk or the folder refused, as opposed to a bug
STORAGE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOTDIR, errno.EFBIG,
                  errno.EISDIR, errno.EEXIST, errno.EIO}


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
    parser.add_argument("--unet-runtime", default=MISSION_RUNTIME, choices=RUNTIMES,
                        help="where the U-Net runs: onnxruntime (default: FP32, one thread, faster) or torch (the "
                             "reference); the same target pixels")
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
    parser.add_argument("--min-free-mb", type=float, default=None,
                        help=f"MB free OUT's filesystem must have, else the mission is refused (default "
                             f"{default_min_free_mb(False):.0f}, {default_min_free_mb(True):.0f} with --record-images: "
                             f"a {MISSION_SIM_S:.0f} s mission's bag and the {BAG_MIN_SPACE_MB} MB rosbag keeps free)")
    args = parser.parse_args(argv)
    if args.min_free_mb is None:
        args.min_free_mb = default_min_free_mb(args.record_images)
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
    if args.min_free_mb < 0:
        errors.append(f"--min-free-mb must be >= 0, got {args.min_free_mb}")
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


def run_mission(args: argparse.Namespace) -> dict:
    """Check OUT and the files the nodes load, fly the mission, check its bag: its summary (OUT/summary.json where
    it could be written), with ``wall_time_total_s`` and the run checks (RUN_CHECK_KEYS)."""
    out = Path(args.out).resolve()
    started = time.monotonic()
    refusal, storage = storage_check(out, args)
    refused = ([refusal] if refusal else []) + preflight(args)
    if refused:
        for _, message in refused:
            print(f"mission: refused before the start: {message}", file=sys.stderr)
        summary = write_fault_summary(out, args, refused[0][0], "; ".join(message for _, message in refused),
                                      storage)
    else:
        started = time.monotonic()  # the mission's wall time, without the checks
        events = Path(tempfile.mkdtemp(prefix="mission_events_")) / LAUNCH_EVENTS  # not in OUT: it may be full
        try:
            timed_out, sockets, renderer = fly(args, out, events)
        except OSError as exc:  # launch.log (RosLaunch opens it): OUT refused a write the probe got through
            if not storage_error(exc) or not str(exc.filename or "").startswith(str(out)):
                raise
            print(f"mission: cannot write to OUT ({exc}); the mission was stopped", file=sys.stderr)
            summary = write_fault_summary(out, args, f"{STORAGE}:write_failed", str(exc), storage)
        else:
            summary = conclude(args, out, timed_out, storage, sockets, events, renderer)
        finally:
            shutil.rmtree(events.parent, ignore_errors=True)
    summary["wall_time_total_s"] = round(time.monotonic() - started, 1)
    return summary


def default_min_free_mb(record_images: bool) -> float:
    """--min-free-mb's default: a long mission's bag (:data:`MISSION_SIM_S`) and what rosbag keeps free.

    :param record_images: the bag holds the camera images too (--record-images)."""
    return BAG_MIN_SPACE_MB + bag_budget_mb(record_images)


def bag_budget_mb(record_images: bool) -> float:
    """MB of bag a mission of MISSION_SIM_S sim seconds records (with the camera images when record_images)."""
    return MISSION_SIM_S * (IMAGE_BAG_MB_PER_SIM_S if record_images else BAG_MB_PER_SIM_S)


def bag_min_space_mb(args: argparse.Namespace) -> int:
    """MB free under which the mission's rosbag record stops recording: what this tool hands the launch file
    (bag_min_space; whole MB, all rosbag reads), never more than --min-free-mb, so the recorder keeps recording on
    any disk the check lets through."""
    return min(BAG_MIN_SPACE_MB, int(args.min_free_mb))


def required_free_mb(args: argparse.Namespace) -> float:
    """MB free OUT must have: --min-free-mb (the recorder stops only under bag_min_space_mb, which is no more)."""
    return float(args.min_free_mb)


def storage_check(out: Path, args: argparse.Namespace) -> Tuple[Optional[Tuple[str, str]], dict]:
    """Whether OUT can take the mission's files, before anything starts: it is created, the last run's summary,
    bag and progress are removed, a probe file is written and removed, and its filesystem has required_free_mb.

    :returns: (done_reason, one-line message) of the refusal or None, and the summary's ``storage`` record (MB
        free and needed, ``write_errors``: the writes of OUT that failed, filled in later)."""
    need = required_free_mb(args)
    storage = {"free_mb": None, "min_free_mb": round(need, 1), "bag_min_space_mb": bag_min_space_mb(args),
               "write_errors": []}
    try:
        out.mkdir(parents=True, exist_ok=True)
        for stale in ("summary.json", "mission.bag", "mission.bag.active", "progress.json"):
            (out / stale).unlink(missing_ok=True)
        atomic_write_bytes(out / ".write_probe", b"mission\n").unlink()
        free = shutil.disk_usage(out).free / MB
    except OSError as exc:
        return (f"{STORAGE}:unwritable", f"OUT {out} cannot be written: {exc}"), storage
    storage["free_mb"] = round(free, 1)
    if free < need:
        return (f"{STORAGE}:low_space",
                f"OUT {out} has {free:.1f} MB free on its filesystem, under the {need:.1f} MB a mission needs "
                f"(--min-free-mb: a bag of up to {bag_budget_mb(args.record_images):.0f} MB, and rosbag record "
                f"stops recording under {storage['bag_min_space_mb']:.0f} MB free)"), storage
    return None, storage


def storage_error(exc: BaseException) -> bool:
    """Whether ``exc`` is a write the disk or the folder refused (full, read-only, no permission, not a folder)."""
    return isinstance(exc, OSError) and exc.errno in STORAGE_ERRNOS


def save_summary(out: Path, summary: dict) -> bool:
    """Write OUT/summary.json atomically; a write OUT refuses is said once on stderr and added to the summary's
    ``storage.write_errors`` (the caller still holds the summary, and prints it). True when written."""
    try:
        atomic_write_json(out / "summary.json", summary, indent=1)
        return True
    except OSError as exc:  # whichever: OUT did not take the file
        message = f"cannot write {out / 'summary.json'}: {exc}"
        print(f"mission: {message}", file=sys.stderr)
        summary.setdefault("storage", {}).setdefault("write_errors", []).append(message)
        return False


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
    return (launch_value(launch_args, "ns") or "").strip("/")


def launch_arguments(args: argparse.Namespace, out: Path) -> List[str]:
    """roslaunch's arguments for the mission: package, launch file and its arguments."""
    launch_file = "waypoint_mission.launch" if args.policy == "waypoint" else "mission.launch"
    launch_args = ["drone_ml_main", launch_file, f"scenario:={args.scenario}", f"seed:={args.seed}",
                   f"sigma:={args.sigma}", f"gps_noise:={args.gps_noise}", f"out:={out}",
                   f"appearance:={args.appearance}"]
    if args.policy != "waypoint":
        launch_args += [f"policy:={args.policy}", f"thesis_mode:={str(args.thesis_mode).lower()}",
                        f"switches:={json.dumps(args.switch_values)}",
                        f"record_images:={str(args.record_images).lower()}", f"unet:={args.unet}",
                        f"unet_runtime:={args.unet_runtime}"]
    launch_args.append(f"bag_min_space:={bag_min_space_mb(args)}M")
    if args.lockstep_pipeline:
        launch_args.append("lockstep_pipeline:=true")
    launch_args += args.launch_arg
    if args.isolated:
        launch_args.append("mavlink:=false")
    return launch_args


def fly(args: argparse.Namespace, out: Path, events: Optional[Path] = None) -> Tuple[bool, Optional[List[str]]]:
    """Run the mission's roslaunch until it ends (the policy node wrote the summary, or a required node died).

    :returns: True when it was stopped at the wall-clock timeout; the sockets the launch had bound beyond
        loopback once its nodes were up (None when that could not be told); the simulator's renderer then (None when
        it could not be told)."""
    timed_out = False
    launch_args = launch_arguments(args, out)
    # isolated: each run its own ROS_HOME (logs, roslaunch's run id files); the master port is its own anyway
    launch = RosLaunch(launch_args, log_path=out / "launch.log", ros_home=out / "ros_home" if args.isolated else None,
                       events_path=events)
    with launch:
        try:  # for `make rviz MASTER=...`, which is all it is for: the mission flies without it
            (out / "ros_master_uri").write_text(launch.env["ROS_MASTER_URI"] + "\n")
        except OSError as exc:
            print(f"mission: cannot write {out / 'ros_master_uri'} ({exc})", file=sys.stderr)
        watch = SocketWatch(launch)
        watch.start()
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
            watch.stopped.set()
        watch.join(timeout=10.0)  # it asks the master at most once more and the launcher once
    return timed_out, watch.sockets, watch.renderer


class SocketWatch(threading.Thread):
    """Once every node of the launch has registered with its master, the sockets the launch bound beyond loopback
    (RosLaunch.sockets_beyond_loopback) into ``sockets``; None while not told (the nodes never all came up, or a
    launcher without that method); and the simulator's ``renderer`` (its ~renderer_used) then."""

    def __init__(self, launch: RosLaunch) -> None:
        super().__init__(name="mission-sockets", daemon=True)
        self.launch = launch
        self.sockets: Optional[List[str]] = None
        self.renderer: Optional[str] = None
        self.stopped = threading.Event()

    def run(self) -> None:
        if not hasattr(self.launch, "sockets_beyond_loopback"):
            return
        try:
            nodes = launch_nodes(self.launch.args)  # as started: a subclass may add launch files
        except RuntimeError as exc:
            print(f"mission: sockets beyond loopback not listed ({exc})", file=sys.stderr)
            return
        alive = lambda: self.launch.alive() and not self.stopped.is_set()  # noqa: E731
        if wait_for_nodes(self.launch.env["ROS_MASTER_URI"], nodes, alive, NODES_UP_WAIT_S):
            try:
                self.sockets = sorted(self.launch.sockets_beyond_loopback())
                self.renderer = simulator_renderer(self.launch.env["ROS_MASTER_URI"], launch_ns(self.launch.args))
            except Exception as exc:  # the launch may be ending meanwhile: the mission does not depend on this
                print(f"mission: run checks incomplete ({type(exc).__name__}: {exc})", file=sys.stderr)


def simulator_renderer(master_uri: str, ns: str) -> str:
    """The simulator's ~renderer_used on the launch's master (mission.launch namespace ``ns``)."""
    import rosgraph

    return str(rosgraph.Master("/mission_tool", master_uri=master_uri).getParam(resolve_in(RENDERER_PARAM, ns)))


def launch_nodes(launch_args: Sequence[str]) -> Set[str]:
    """The full names of the nodes the launch starts (roslaunch --nodes); RuntimeError when roslaunch cannot tell."""
    done = subprocess.run(["roslaunch", "--nodes", *launch_args], capture_output=True, text=True, timeout=120)
    nodes = set(done.stdout.split())
    if done.returncode != 0 or not nodes:
        raise RuntimeError(f"roslaunch --nodes: {(done.stderr.strip().splitlines() or ['no nodes'])[-1]}")
    return nodes


def wait_for_nodes(master_uri: str, nodes: Set[str], alive: Callable[[], bool], timeout: float) -> bool:
    """Poll the master until every node of ``nodes`` is registered (True), ``alive()`` turns False or the
    timeout passes (False). A node registers with its first publisher (rosout), once its servers are bound."""
    import rosgraph

    master = rosgraph.Master("/mission_tool", master_uri=master_uri)
    deadline = time.monotonic() + timeout
    while alive() and time.monotonic() < deadline:
        try:
            up = {name for kind in master.getSystemState() for _, names in kind for name in names}
        except (OSError, rosgraph.MasterException):  # the master is not up yet
            up = set()
        if nodes <= up:
            return True
        time.sleep(1.0)
    return False


_DIED = re.compile(r"REQUIRED process \[([A-Za-z0-9_]+)-\d+\] has died")
_ESCAPES = re.compile(r"\x1b\[[0-9;]*[A-Za-z]|\x1b\][^\x07]*\x07")  # the colours and window title roslaunch writes
_FATAL = re.compile(r"^\[FATAL\] \[[^\]]*\]: (.+)$")  # rospy.logfatal as it reaches the screen
_RAISED = re.compile(r"^[A-Za-z_][\w.]*(?:Error|Exception): .+$")  # the last line of a traceback
_TRACEBACK_LINES = 60  # a dying node's traceback is printed just before roslaunch reports its death
_LAUNCH_ERROR = re.compile(r"(?:RLException|^roslaunch: error): (.+)$")  # a launch roslaunch could not start


def fault_reason(events: Path, timed_out: bool) -> str:
    """Why a mission ended without its summary: the required node roslaunch saw die (its ProcessListener's record,
    OUT/launch_events.jsonl), else timeout / unknown."""
    died = launch_events.first_required_death(events)
    if died is not None:
        return f"{NODE_DIED}:{died['node']}"
    return "timeout" if timed_out else "ended_without_summary"


def fault_detail(launch_log: Path, events: Path, reason: str) -> Optional[str]:
    """A fault in one line: for ``node_died:<node>`` the node's exit code (or signal, from launch_events) and its
    last fatal message in launch.log (else the last exception printed before it died); roslaunch's own error when
    it could not start the mission; None when nothing more is known."""
    text = launch_log.read_text(errors="replace") if launch_log.exists() else ""
    lines = [_ESCAPES.sub("", line).strip() for line in text.splitlines()]
    if reason.startswith(NODE_DIED + ":"):
        return _death(lines, launch_events.first_required_death(events))
    for i, line in enumerate(lines):
        refused = _LAUNCH_ERROR.search(line)
        if refused:
            said = refused.group(1)
            follow = lines[i + 1] if said.endswith(":") and i + 1 < len(lines) else ""
            return f"roslaunch: {said} {follow}".strip()
    return None


def _death(lines: List[str], died: Optional[dict]) -> Optional[str]:
    """'<node> exited with code N: <its last words>': the code from roslaunch's record of the death, the words
    from the lines of launch.log before roslaunch reported it."""
    if died is None:
        return None
    node, code = died["node"], died.get("exit_code")
    at = next((i for i, line in enumerate(lines) if (m := _DIED.search(line)) and m.group(1) == node), len(lines))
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


def fault_summary(out: Path, args: argparse.Namespace, reason: str, fault: Optional[str] = None) -> dict:
    """The summary after a fault: the policy node's last progress (targets reached so far) or the bare run,
    success false, ``done_reason`` the fault, ``fault`` what is known about it (when anything is)."""
    try:
        summary = json.loads((out / "progress.json").read_text())
    except (OSError, ValueError):  # none (no target reached, nothing started), or OUT unreadable
        summary = {
            "scenario": args.scenario, "policy": args.policy, "seed": args.seed, "appearance": args.appearance,
            "noise_sigma": args.sigma, "gps_noise_sigma": args.gps_noise, "unet": args.unet,
            "unet_runtime": args.unet_runtime, "targets_reached": 0,
            "per_target": [],
            "mission_time_s": None, "localization_error_m": {"mean": None, "max": None}, "real_time_factor": None,
            "lockstep_wall": None, "cpu_ms_per_sim_s": None, "revisits": 0, "fallbacks": {}}
    summary.update(success=False, done_reason=reason)
    if fault:
        summary["fault"] = fault
    return summary


def write_fault_summary(out: Path, args: argparse.Namespace, reason: str, fault: Optional[str] = None,
                        storage: Optional[dict] = None) -> dict:
    """:func:`fault_summary` with the ``storage`` record, written atomically to OUT/summary.json where OUT takes
    it (:func:`save_summary`); returned either way."""
    summary = fault_summary(out, args, reason, fault)
    if storage is not None:
        summary["storage"] = storage
    save_summary(out, summary)
    return summary


def conclude(args: argparse.Namespace, out: Path, timed_out: bool, storage: dict,
             sockets: Optional[List[str]], events: Path, renderer: Optional[str] = None) -> dict:
    """The summary of a flown mission: the policy node's, else one made from the log (why it ended without), with
    the run checks: ``storage``, ``bag_check`` (:func:`check_mission_bag`) and ``sockets_beyond_loopback``; saved
    to OUT/summary.json where OUT takes it."""
    try:
        summary = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):  # the node wrote none (a fault), or OUT refused it (the node died of that)
        fault = fault_reason(events, timed_out)
        detail = fault_detail(out / "launch.log", events, fault)
        print(f"mission: the mission ended without its summary ({fault}{': ' + detail if detail else ''}); "
              f"see {out / 'launch.log'}", file=sys.stderr)
        summary = fault_summary(out, args, fault, detail)
    bag = check_mission_bag(args, out, summary)
    if not bag["ok"]:
        print(f"mission: the bag failed its check: {bag['reason']}", file=sys.stderr)
    summary.update(storage=storage, bag_check=bag, sockets_beyond_loopback=sockets, renderer=renderer)
    save_summary(out, summary)
    return summary


def check_mission_bag(args: argparse.Namespace, out: Path, summary: dict) -> dict:
    """:func:`check_bag` of OUT/mission.bag against what the launch file gave its recorder and the summary's end."""
    ns = launch_ns(args.launch_arg)
    if (launch_value(args.launch_arg, "record") or "true").lower() in ("false", "0"):
        return {"ok": True, "reason": "not recorded (record:=false)"}
    try:
        topics = recorder_topics(launch_arguments(args, out), resolve_in("mission_bag", ns))
    except RuntimeError as exc:
        return {"ok": False, "reason": f"the recorder's topics are unknown: {exc}"}
    status = resolve_in(protocol.STATUS_TOPIC, ns)
    return check_bag(out / "mission.bag", topics, status if status in topics else None, summary.get("episode_time_s"))


def launch_value(launch_args: Sequence[str], name: str) -> Optional[str]:
    """The value of launch argument ``name`` among NAME:=VALUE arguments (the last one, as roslaunch), else None."""
    values = [a.split(":=", 1)[1] for a in launch_args if a.startswith(name + ":=")]
    return values[-1] if values else None


def recorder_topics(launch_args: Sequence[str], node: str) -> List[str]:
    """The topics the launch's recorder ``node`` (rosbag record) is given, as roslaunch resolves its args
    (namespace, image topics); RuntimeError when roslaunch cannot tell."""
    done = subprocess.run(["roslaunch", "--args", node, *launch_args], capture_output=True, text=True, timeout=120)
    words = shlex.split(done.stdout) if done.returncode == 0 else []
    at = next((i for i, word in enumerate(words) if word.endswith("/record")), None)
    if at is None:
        raise RuntimeError(f"roslaunch --args {node}: "
                           f"{(done.stderr.strip().splitlines() or ['no rosbag record command'])[-1]}")
    topics, skip = [], False
    for word in words[at + 1:]:
        if skip or word in ("-O", "-o", "--output-name", "--output-prefix"):  # an option and its value
            skip = not skip
        elif not word.startswith("-") and ":=" not in word:  # not --min-space=..., nor __name:=...
            topics.append(word)
    return topics


def check_bag(path: Path, topics: Sequence[str], status_topic: Optional[str] = None,
              episode_time_s: Optional[float] = None, tolerance_s: float = BAG_END_TOLERANCE_S) -> dict:
    """Whether a mission's bag holds its record: it opens with its index (rosbag.Bag: a bag the recorder never
    closed, or one cut short, does not), each of ``topics`` has messages, and with ``status_topic`` its last
    message is no earlier than the mission's end less tolerance_s (a recorder that stopped recording, e.g. under
    its --min-space, leaves a bag that ends early).

    :param episode_time_s: the summary's end of the episode on the episode clock, placed in sim time by the
        bag's statuses (:func:`mission_end_t`); None: no end to check against.
    :returns: {"ok", "reason" (None when ok), "messages", "end_t", "mission_end_t", "missing_topics"}."""
    import rosbag

    if not path.exists():
        active = path.with_name(path.name + ".active")
        unclosed = f" ({active.name} is there: the recorder never closed it, so it has no index)" \
            if active.exists() else ""
        return {"ok": False, "reason": f"no bag at {path}{unclosed}"}
    try:
        with rosbag.Bag(str(path)) as bag:
            counts = {t: i.message_count for t, i in bag.get_type_and_topic_info().topics.items()}
            end_t = bag.get_end_time() if sum(counts.values()) else None
            statuses = [(m.t, m.t_episode) for _, m, _ in bag.read_messages(topics=[status_topic])] \
                if status_topic else []
    except Exception as exc:  # rosbag's own errors, struct, genpy or OS errors: each says the file is damaged
        return {"ok": False, "reason": f"{path} is not a readable, indexed bag ({type(exc).__name__}: {exc})"}
    missing = [t for t in topics if not counts.get(t)]
    end = mission_end_t(statuses, episode_time_s)
    result = {"ok": True, "reason": None, "messages": sum(counts.values()),
              "end_t": None if end_t is None else round(end_t, 3),
              "mission_end_t": None if end is None else round(end, 3), "missing_topics": missing}
    if missing:
        result.update(ok=False, reason=f"no messages on {', '.join(missing)}")
    elif end is not None and end_t < end - tolerance_s:
        result.update(ok=False, reason=f"the bag ends at {end_t:.2f} s sim, {end - end_t:.2f} s before the mission's "
                                       f"end at {end:.2f} s: its recorder stopped recording (cut short)")
    return result


def mission_end_t(statuses: Sequence[Tuple[float, float]], episode_time_s: Optional[float]) -> Optional[float]:
    """Sim time of the mission's end: the start of the episode clock (the t less t_episode of a status after the
    clock started; else the last status, the clock starting no earlier) plus ``episode_time_s``.

    :param statuses: (t, t_episode) of the bag's statuses, in order. None when either is missing."""
    if episode_time_s is None or not statuses:
        return None
    running = [t - t_episode for t, t_episode in statuses if t_episode > 0]
    return (running[0] if running else statuses[-1][0]) + float(episode_time_s)


def run_isolated(argv: List[str]) -> dict:
    """One mission for a run pool (agri_uav/run_pool.py): its own ROS_HOME, no MAVLink ports; its summary."""
    args = parse(list(argv) + ["--isolated"])
    summary = run_mission(args)
    local = Path(args.out) / "summary.json"
    # ran on another machine: keep a copy here (where this one takes it; not again where OUT refused it)
    if not local.exists() and not (summary.get("storage") or {}).get("write_errors"):
        save_summary(Path(args.out), summary)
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


def make_plots(args: argparse.Namespace, summary: dict) -> None:
    """OUT/plots from the bag (drone_ml_main.results.plots). A figure a fault's bag lacks the data for is said and
    skipped; a write OUT refuses is also added to the summary's ``storage.write_errors`` (saved again where OUT
    takes it), since the run then lacks files it should have."""
    out = Path(args.out).resolve()
    if args.no_plots or not (out / "mission.bag").exists():
        return
    try:
        from drone_ml_main.results import plots

        plots.main([str(out / "mission.bag"), "--out", str(out / "plots")])
    except Exception as exc:  # a fault's bag may lack what a figure needs: the summary still stands
        print(f"mission: no plots ({type(exc).__name__}: {exc})", file=sys.stderr)
        if storage_error(exc):
            summary.setdefault("storage", {}).setdefault("write_errors", []).append(
                f"cannot write {out / 'plots'}: {exc}")
            save_summary(out, summary)


def exit_code(summary: dict) -> int:
    """0 for a successful mission whose record is whole (its bag passed the check, OUT took every file), else
    EXIT_FAILED."""
    whole = (summary.get("bag_check") or {}).get("ok") and not (summary.get("storage") or {}).get("write_errors")
    return 0 if summary.get("success") and whole else EXIT_FAILED


def main(argv: Optional[List[str]] = None) -> int:
    args = parse(argv)
    summary = run_mission(args)
    make_plots(args, summary)
    print_summary(summary, str(Path(args.out).resolve()))
    return exit_code(summary)


if __name__ == "__main__":
    sys.exit(main())
