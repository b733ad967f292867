"""rviz and the mission_markers node as processes: started on a display (a private Xvfb when none), waited for,
screenshotted, stopped by their PIDs.

API (used by tools/mission.py / ``make demo``; ``env`` is the running mission's ROS environment, e.g. RosLaunch.env):

    cap = RvizCapture(out_dir, env).start()      # Xvfb if no display is given/set, rviz, the mission_markers node
    cap.snapshot()                               # -> out_dir/rviz_00.png (then rviz_01.png, ...); or snapshot("x")
    cap.stop()                                   # stops what it started, by PID (also: `with RvizCapture(...)`)

    capture(out_dir, display=None, times=[20, 40], env=env)   # one call: start, shots at those seconds, stop

The display: ``display=":N"`` uses that X display (the caller's Xvfb or the user's screen); ``display=None`` uses
$DISPLAY of ``env`` / the process when set, else starts a private ``Xvfb :N`` on a free display number (its PID
recorded and stopped by :meth:`RvizCapture.stop`); ``headless=True`` always starts a private Xvfb. Under Xvfb the GL
is Mesa's software rasteriser (LIBGL_ALWAYS_SOFTWARE=1); rviz runs with --disable-anti-aliasing.

Readiness: the rviz window is mapped (``xdotool search --sync --onlyvisible --class rviz``, bounded), then
``settle_s`` more seconds for the panels to get their first images. Screenshots are of the root window
(``import -window root``, else ``xwd -root | convert``).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

from drone_ml_main.launcher import stop_process
from drone_ml_main.results.rviz.display import Xvfb, screenshot
from drone_ml_main.results.rviz.images import camera_panels_have_content, image_has_content
from drone_ml_main.results.rviz.window import CONFIG_PATH, IMAGE_DISPLAYS, WINDOW_SIZE


class RvizCapture:
    """rviz with mission.rviz on a display (a private Xvfb when none), the markers node, and screenshots.

    ``env``: the ROS environment of the running mission (ROS_MASTER_URI...; default os.environ). ``markers``:
    also run a mission_markers node (publishes mission_markers and mission_path; its name is unique, so it never
    replaces a mission_markers node a launch file started; pass markers=False then). ``log_dir``: where rviz.log /
    markers.log go (default out_dir). ``settle_s``: wall seconds to wait after the window is mapped. ``ns``: the
    mission's namespace (mission.launch ns; "" the root, None: ``env``'s ROS_NAMESPACE): rviz and the markers node
    start in it, so mission.rviz's relative topics are that mission's (/m1/prediction_img, ...); tf stays global.
    """

    def __init__(self, out_dir: Path, env: Optional[Dict[str, str]] = None, display: Optional[str] = None,
                 config: Optional[Path] = None, headless: Optional[bool] = None, markers: bool = True,
                 size: Tuple[int, int] = WINDOW_SIZE, settle_s: float = 3.0, log_dir: Optional[Path] = None,
                 python: Optional[str] = None, ns: Optional[str] = None) -> None:
        self.out_dir = Path(out_dir)
        self.env: Dict[str, str] = dict(env if env is not None else os.environ)
        if ns is not None and ns.strip("/"):
            self.env["ROS_NAMESPACE"] = "/" + ns.strip("/")
        elif ns is not None:  # the root, whatever the shell exported
            self.env.pop("ROS_NAMESPACE", None)
        self.config = Path(config) if config is not None else CONFIG_PATH
        self.size = size
        self.settle_s = settle_s
        self.markers = markers
        self.log_dir = Path(log_dir) if log_dir is not None else self.out_dir
        self.python = python or sys.executable
        if headless is None:
            headless = display is None and not self.env.get("DISPLAY")
        self.headless = headless
        self.display = display if display is not None else (None if headless else self.env.get("DISPLAY"))
        self.xvfb: Optional[Xvfb] = None
        self.rviz: Optional[subprocess.Popen] = None
        self.marker_node: Optional[subprocess.Popen] = None
        self.window_id: Optional[str] = None
        self.shots: List[Path] = []
        self._logs: List = []
        self._lock = threading.Lock()
        self._periodic: Optional[threading.Thread] = None
        self._halt = threading.Event()

    # context manager
    def __enter__(self) -> "RvizCapture":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def _child_env(self) -> Dict[str, str]:
        env = dict(self.env)
        env["DISPLAY"] = self.display or ""
        if self.xvfb is not None:
            env.setdefault("LIBGL_ALWAYS_SOFTWARE", "1")
        env.setdefault("QT_X11_NO_MITSHM", "1")
        env.setdefault("XDG_RUNTIME_DIR", f"/tmp/runtime-{os.getuid()}")
        Path(env["XDG_RUNTIME_DIR"]).mkdir(mode=0o700, exist_ok=True)
        return env

    def _log(self, name: str):
        self.log_dir.mkdir(parents=True, exist_ok=True)
        f = open(self.log_dir / name, "w")
        self._logs.append(f)
        return f

    def start(self, timeout: float = 60.0) -> "RvizCapture":
        """Start (Xvfb), the markers node and rviz, and wait until the rviz window is mapped (RuntimeError if not)."""
        if not self.config.is_file():
            raise FileNotFoundError(f"no rviz config at {self.config}")
        if shutil.which("rviz") is None:
            raise RuntimeError("rviz is not installed (Debian: apt-get install rviz)")
        self.out_dir.mkdir(parents=True, exist_ok=True)
        try:
            if self.headless:
                self.xvfb = Xvfb(self.size).start()
                self.display = self.xvfb.display
            env = self._child_env()
            if self.markers:
                self.marker_node = subprocess.Popen(
                    [self.python, "-m", "drone_ml_main.nodes.mission_markers",
                     f"__name:=mission_markers_rviz_{os.getpid()}"],
                    env=env,
                    stdout=self._log("markers.log"), stderr=subprocess.STDOUT, start_new_session=True)
            self.rviz = subprocess.Popen(["rviz", "-d", str(self.config), "--disable-anti-aliasing"], env=env,
                                         stdout=self._log("rviz.log"), stderr=subprocess.STDOUT,
                                         start_new_session=True)
            self.window_id = self.wait_window(timeout)
            if self.settle_s > 0:
                time.sleep(self.settle_s)
        except BaseException:
            self.stop()
            raise
        return self

    def wait_window(self, timeout: float = 60.0) -> str:
        """Block until rviz's main window is mapped; its X window id."""
        env = self._child_env()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.rviz is None or self.rviz.poll() is not None:
                raise RuntimeError(f"rviz exited (code {self.rviz.returncode if self.rviz else None}); see "
                                   f"{self.log_dir / 'rviz.log'}")
            try:
                left = max(1.0, min(5.0, deadline - time.monotonic()))
                r = subprocess.run(["xdotool", "search", "--sync", "--onlyvisible", "--class", "rviz"], env=env,
                                   capture_output=True, text=True, timeout=left)
            except subprocess.TimeoutExpired:
                continue
            ids = r.stdout.split()
            if r.returncode == 0 and ids:
                return ids[-1]
        raise RuntimeError(f"no rviz window on {self.display} within {timeout:.0f} s; see {self.log_dir / 'rviz.log'}")

    def alive(self) -> bool:
        return self.rviz is not None and self.rviz.poll() is None

    def snapshot(self, name: Optional[str] = None) -> Path:
        """Screenshot of the whole display into out_dir/rviz_XX.png (XX = 00, 01, ...) or out_dir/<name>.png."""
        if self.display is None:
            raise RuntimeError("RvizCapture not started")
        with self._lock:
            if name is None:
                name = f"rviz_{len(self.shots):02d}"
            path = self.out_dir / (name if name.endswith(".png") else name + ".png")
            screenshot(path, self.display)
            self.shots.append(path)
        return path

    def start_periodic(self, interval: float = 5.0, max_shots: int = 20, first_after: float = 0.0) -> None:
        """Take a snapshot every ``interval`` s (wall) in a background thread, at most ``max_shots``, until
        :meth:`stop` (or rviz exits). For a mission: start it once rviz is up, stop it when the mission ends."""
        if self._periodic is not None:
            return

        def run() -> None:
            if self._halt.wait(first_after):
                return
            for _ in range(max_shots):
                if not self.alive():
                    return
                try:
                    self.snapshot()
                except (RuntimeError, subprocess.TimeoutExpired, OSError):
                    pass
                if self._halt.wait(interval):
                    return

        self._halt.clear()
        self._periodic = threading.Thread(target=run, name="rviz-snapshots", daemon=True)
        self._periodic.start()

    def shot_report(self) -> List[Dict[str, object]]:
        """Per screenshot: file, whole-screen content, and which image panels show a real image with cubes."""
        names = [n for n, _ in IMAGE_DISPLAYS]
        report = []
        for p in list(self.shots):
            if not p.exists():
                continue
            panels = camera_panels_have_content(p, names)
            report.append({"file": p.name, "content": image_has_content(p), "panels": panels,
                           "camera_and_mask": bool(panels.get(names[0]) and panels.get(names[1]))})
        return report

    def best_shot(self) -> Optional[Path]:
        """The first screenshot in which the camera and the U-Net mask panels both show the cubes, or None."""
        for r in self.shot_report():
            if r["camera_and_mask"]:
                return self.out_dir / str(r["file"])
        return None

    def write_index(self) -> Path:
        """out_dir/rviz_index.json: the shot report and the best (mid-mission) shot."""
        report = self.shot_report()
        best = next((r["file"] for r in report if r["camera_and_mask"]), None)
        path = self.out_dir / "rviz_index.json"
        path.write_text(json.dumps({"config": str(self.config), "display": self.display, "shots": report,
                                    "best": best}, indent=2) + "\n")
        return path

    def stop(self) -> None:
        """Stop the snapshot thread, rviz, the markers node and the private Xvfb (each by its PID); write the
        index of the shots taken (rviz_index.json)."""
        self._halt.set()
        if self._periodic is not None:
            self._periodic.join(timeout=90.0)
            self._periodic = None
        stop_process(self.rviz)
        self.rviz = None
        stop_process(self.marker_node)
        self.marker_node = None
        if self.xvfb is not None:
            self.xvfb.stop()
            self.xvfb = None
        for f in self._logs:
            f.close()
        self._logs = []
        if self.shots:
            try:
                self.write_index()
            except (OSError, ValueError):
                pass


def capture(out_dir: Path, display: Optional[str] = None, times: Optional[Sequence[float]] = None,
            interval: Optional[float] = None, count: int = 3, env: Optional[Dict[str, str]] = None,
            stop_when=None, **kw) -> List[Path]:
    """Start rviz (see :class:`RvizCapture`), screenshot it at ``times`` (s after the window is ready) or every
    ``interval`` s (``count`` shots; default: 3 shots 10 s apart), stop it; the PNG paths.

    ``stop_when``: optional callable; when it returns True (e.g. the mission ended) no further shots are taken.
    """
    if times is None:
        step = 10.0 if interval is None else float(interval)
        times = [i * step for i in range(max(1, count))]
    cap = RvizCapture(out_dir, env=env, display=display, **kw).start()
    t0 = time.monotonic()
    try:
        for t in sorted(float(x) for x in times):
            while time.monotonic() - t0 < t:
                if stop_when is not None and stop_when():
                    return cap.shots
                time.sleep(0.2)
            if not cap.alive():
                break
            cap.snapshot()
    finally:
        cap.stop()
    return cap.shots
