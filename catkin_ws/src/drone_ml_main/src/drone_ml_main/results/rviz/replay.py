"""A recorded mission played back into rviz: ``rosbag play --clock`` of its bag, with /use_sim_time set, against a
master (a fresh one of its own unless told which), while rviz shows mission.rviz (:class:`.supervisor.RvizCapture`).

    with BagReplay(bag, out_dir, display=":0") as replay:   # master, use_sim_time, robot_description, rviz
        replay.play(0.0, 5.0)                              # bag seconds 0..5 (from the bag's start), blocking
        replay.snapshot("t5")                              # rviz as the bag stood at 5 s: its clock stops there
        replay.play(5.0)                                   # the rest

What rviz can draw comes from the bag and the master: the mission's bag (mission.launch's recorder) holds /tf
(map -> base_link), /tf_static (base_link -> the frontal / downward camera links and optical frames), the frontal
camera_info, the control node's debug stream, /gazebo/model_states and the ground truth odometry (the last three feed
the mission_markers node: targets and flown path). robot_description (the Iris) is a parameter, not a topic, so the
replay sets it from uav_sim_bridge's urdf/iris.urdf when the master has none. The terrain and trees
(scene_markers) are not in the bag. Between two :meth:`BagReplay.play` calls /clock stands still, so rviz's TF frames
neither move nor time out.
"""
from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path
from typing import Dict, List, Optional

from drone_ml_main.launcher import free_port, stop_process
from drone_ml_main.names import mission_namespace, resolve_in
from drone_ml_main.params import PACKAGE_DIR
from drone_ml_main.results.rviz.supervisor import RvizCapture

IRIS_URDF: Path = PACKAGE_DIR.parent / "uav_sim_bridge" / "urdf" / "iris.urdf"
CALLER_ID = "/rviz_replay"


def iris_urdf() -> Path:
    """uav_sim_bridge's urdf/iris.urdf: beside this package in a source tree, else where rospkg finds it."""
    if IRIS_URDF.is_file():
        return IRIS_URDF
    import rospkg

    return Path(rospkg.RosPack().get_path("uav_sim_bridge")) / "urdf" / "iris.urdf"


def bag_namespace(bag: Path) -> str:
    """The namespace the mission of ``bag`` was flown in ("" the root, also for a bag without a debug stream)."""
    import rosbag

    with rosbag.Bag(str(bag)) as b:
        topics = list(b.get_type_and_topic_info().topics)
    try:
        return mission_namespace(topics)
    except ValueError:
        return ""


def master_online(uri: str) -> bool:
    """A ROS master answers at ``uri``."""
    import rosgraph

    return bool(rosgraph.is_master_online(master_uri=uri))


class PrivateMaster:
    """``rosmaster --core -p PORT`` on a free port, stopped by its PID; ``uri`` once started."""

    def __init__(self, log_path: Optional[Path] = None) -> None:
        self.port = free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self.log_path = log_path
        self.process: Optional[subprocess.Popen] = None

    def start(self, timeout: float = 30.0) -> "PrivateMaster":
        log = open(self.log_path, "w") if self.log_path is not None else subprocess.DEVNULL
        try:
            self.process = subprocess.Popen(["rosmaster", "--core", "-p", str(self.port)], stdout=log,
                                            stderr=subprocess.STDOUT, start_new_session=True)
        finally:
            if self.log_path is not None:
                log.close()  # the child holds its own descriptor
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and self.process.poll() is None:
            if master_online(self.uri):
                return self
            time.sleep(0.2)
        self.stop()
        raise RuntimeError(f"no ROS master came up at {self.uri} within {timeout:.0f} s")

    def stop(self) -> None:
        stop_process(self.process)
        self.process = None


class BagReplay:
    """rviz (mission.rviz, see :class:`RvizCapture`) and ``rosbag play --clock`` of ``bag`` into it.

    :param bag: the mission's bag (mission.launch's OUT/mission.bag).
    :param out_dir: screenshots, rviz.log, markers.log, rosbag_play.log, rosmaster.log.
    :param env: the ROS environment; its ROS_MASTER_URI is used only with ``own_master=False``.
    :param own_master: start a fresh master of its own (True), or use ``env``'s (False: it must be running).
    :param ns: the mission's namespace; None: the bag's (:func:`bag_namespace`).
    :param kw: for :class:`RvizCapture` (display, headless, markers, settle_s, config, size).
    """

    def __init__(self, bag: Path, out_dir: Path, env: Optional[Dict[str, str]] = None, own_master: bool = True,
                 ns: Optional[str] = None, **kw) -> None:
        self.bag = Path(bag)
        self.out_dir = Path(out_dir)
        self.env: Dict[str, str] = dict(env if env is not None else os.environ)
        self.own_master = own_master
        self.ns = ns
        self.kw = kw
        self.master: Optional[PrivateMaster] = None
        self.rviz: Optional[RvizCapture] = None
        self.player: Optional[subprocess.Popen] = None
        self._log = None

    def __enter__(self) -> "BagReplay":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self, timeout: float = 60.0) -> "BagReplay":
        """The master (fresh, or ``env``'s), /use_sim_time and robot_description on it, then rviz (window mapped)."""
        if not self.bag.is_file():
            raise FileNotFoundError(f"no bag at {self.bag}")
        self.out_dir.mkdir(parents=True, exist_ok=True)
        if self.ns is None:
            self.ns = bag_namespace(self.bag)
        try:
            if self.own_master:
                self.master = PrivateMaster(self.out_dir / "rosmaster.log").start()
                self.env["ROS_MASTER_URI"] = self.master.uri
            elif not master_online(self.env.get("ROS_MASTER_URI", "")):
                raise RuntimeError(f"no ROS master at {self.env.get('ROS_MASTER_URI')!r}")
            self._set_params()
            self.rviz = RvizCapture(self.out_dir, self.env, ns=self.ns, **self.kw).start(timeout=timeout)
        except BaseException:
            self.stop()
            raise
        return self

    def _set_params(self) -> None:
        """/use_sim_time (before rviz starts: it reads it once) and the Iris's robot_description when missing."""
        import rosgraph

        master = rosgraph.Master(CALLER_ID, master_uri=self.env["ROS_MASTER_URI"])
        master.setParam("/use_sim_time", True)
        description = resolve_in("robot_description", self.ns or "")
        if not master.hasParam(description):
            master.setParam(description, iris_urdf().read_text())

    def play_command(self, start: float = 0.0, duration: Optional[float] = None, rate: float = 1.0,
                     loop: bool = False) -> List[str]:
        """The ``rosbag play`` command: --clock, from ``start`` s into the bag, ``duration`` s of it (None: to its
        end), at ``rate``; latched topics (/tf_static) stay latched, as rosbag play keeps what the bag recorded."""
        cmd = ["rosbag", "play", "--clock", "--quiet", "-s", f"{start:g}", "-r", f"{rate:g}"]
        if duration is not None:
            cmd += ["-u", f"{duration:g}"]
        if loop:
            cmd.append("--loop")
        return cmd + [str(self.bag)]

    def play(self, start: float = 0.0, duration: Optional[float] = None, rate: float = 1.0, loop: bool = False,
             wait: bool = True, timeout: Optional[float] = None) -> subprocess.Popen:
        """Play (part of) the bag into rviz (a player still running from an earlier call is stopped first); with
        ``wait`` block until rosbag play has finished (RuntimeError when it failed, subprocess.TimeoutExpired after
        ``timeout`` s). The player process either way (stopped by :meth:`stop` when still running)."""
        if self.rviz is None:
            raise RuntimeError("BagReplay not started")
        self._stop_player()
        if self._log is None:
            self._log = open(self.out_dir / "rosbag_play.log", "a")
        self.player = subprocess.Popen(self.play_command(start, duration, rate, loop), env=self.env,
                                       stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT,
                                       start_new_session=True)
        if wait:
            code = self.player.wait(timeout=timeout)
            if code != 0:
                raise RuntimeError(f"rosbag play exited with code {code}; see {self.out_dir / 'rosbag_play.log'}")
        return self.player

    def playing(self) -> bool:
        return self.player is not None and self.player.poll() is None

    def snapshot(self, name: Optional[str] = None) -> Path:
        """A screenshot of rviz (see :meth:`RvizCapture.snapshot`)."""
        if self.rviz is None:
            raise RuntimeError("BagReplay not started")
        return self.rviz.snapshot(name)

    def alive(self) -> bool:
        return self.rviz is not None and self.rviz.alive()

    def _stop_player(self) -> None:
        stop_process(self.player)
        self.player = None

    def stop(self) -> None:
        """Stop rosbag play, rviz (and what it started) and the private master, each by its PID."""
        self._stop_player()
        if self.rviz is not None:
            self.rviz.stop()
            self.rviz = None
        if self.master is not None:
            self.master.stop()
            self.master = None
        if self._log is not None:
            self._log.close()
            self._log = None
