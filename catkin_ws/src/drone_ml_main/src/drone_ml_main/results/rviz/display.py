"""X displays for rviz: a private virtual display (Xvfb on a free number, stopped by its PID) and screenshots of a
display (``import -window root``, else ``xwd -root | convert``)."""
from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path
from typing import Optional, Tuple

from drone_ml_main.launcher import stop_process
from drone_ml_main.results.rviz.window import WINDOW_SIZE


def free_display(start: int = 90, stop: int = 300) -> int:
    """An X display number with neither a lock file nor a socket."""
    for n in range(start, stop):
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            return n
    raise RuntimeError(f"no free X display number in {start}..{stop - 1}")


class Xvfb:
    """A private virtual display: ``Xvfb :N -screen 0 WxHx24`` (N free), stopped by its PID."""

    def __init__(self, size: Tuple[int, int] = WINDOW_SIZE, number: Optional[int] = None) -> None:
        self.size = size
        self.number = number
        self.process: Optional[subprocess.Popen] = None

    @property
    def display(self) -> str:
        return f":{self.number}"

    @property
    def pid(self) -> Optional[int]:
        return self.process.pid if self.process is not None else None

    def start(self, timeout: float = 10.0) -> "Xvfb":
        if shutil.which("Xvfb") is None:
            raise RuntimeError("Xvfb is not installed (Debian: apt-get install xvfb)")
        for _ in range(5):
            if self.number is None:
                self.number = free_display()
            cmd = ["Xvfb", self.display, "-screen", "0", f"{self.size[0]}x{self.size[1]}x24", "-nolisten", "tcp",
                   "+extension", "GLX", "+extension", "RANDR", "-noreset"]
            self.process = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                            start_new_session=True)
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline and self.process.poll() is None:
                if Path(f"/tmp/.X11-unix/X{self.number}").exists():
                    ok = subprocess.run(["xdpyinfo", "-display", self.display], capture_output=True).returncode == 0 \
                        if shutil.which("xdpyinfo") else True
                    if ok:
                        return self
                time.sleep(0.1)
            stop_process(self.process)
            self.process, self.number = None, None  # taken meanwhile, or too slow: try another number
        raise RuntimeError("could not start Xvfb")

    def stop(self) -> None:
        stop_process(self.process)
        self.process = None

    def __enter__(self) -> "Xvfb":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def screenshot(path: Path, display: str, window: str = "root") -> Path:
    """The X root window (or a window id) as PNG: ImageMagick ``import``, else ``xwd | convert``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, DISPLAY=display)
    tmp = path.with_name(path.stem + ".tmp.png")
    if shutil.which("import"):
        r = subprocess.run(["import", "-display", display, "-window", window, str(tmp)], env=env,
                           capture_output=True, timeout=60)
        if r.returncode == 0 and tmp.exists():
            tmp.replace(path)
            return path
    if shutil.which("xwd") and shutil.which("convert"):
        xwd = subprocess.run(["xwd", "-display", display, "-silent"] + (["-root"] if window == "root" else
                                                                          ["-id", window]),
                             capture_output=True, timeout=60)
        if xwd.returncode == 0:
            r = subprocess.run(["convert", "xwd:-", f"png:{tmp}"], input=xwd.stdout, capture_output=True, timeout=60)
            if r.returncode == 0 and tmp.exists():
                tmp.replace(path)
                return path
    raise RuntimeError(f"could not take a screenshot of display {display} (need ImageMagick import, or xwd + convert)")
