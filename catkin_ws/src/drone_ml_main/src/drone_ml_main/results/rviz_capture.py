"""rviz with config/mission.rviz, on the user's display or headless on Xvfb, and screenshots of it: the command line
and the one import of the :mod:`drone_ml_main.results.rviz` modules, which hold each idea.

API (used by tools/mission.py / ``make demo``; ``env`` is the running mission's ROS environment, e.g. RosLaunch.env):

    cap = RvizCapture(out_dir, env).start()      # Xvfb if no display is given/set, rviz, the mission_markers node
    cap.snapshot()                               # -> out_dir/rviz_00.png (then rviz_01.png, ...); or snapshot("x")
    cap.stop()                                   # stops what it started, by PID (also: `with RvizCapture(...)`)

    capture(out_dir, display=None, times=[20, 40], env=env)   # one call: start, shots at those seconds, stop
    image_has_content(path, region=None)          # True when the PNG (region) is not blank / black / uniform
    camera_panels_have_content(path)              # the three image panels (camera, U-Net mask, contours)
    BagReplay(bag, out_dir, display=...)          # a mission's bag played (--clock, use_sim_time) into that rviz

Where each lives: rviz.window (mission.rviz's path, size, QMainWindow State, the regions of a screenshot),
rviz.display (Xvfb, screenshot), rviz.images (the checks on a screenshot), rviz.supervisor (RvizCapture, capture),
rviz.replay (BagReplay), rviz.cli (the command line; its docstring lists the subcommands: open, shot, check, state,
replay). docs/rviz.md has the whole picture.
"""
from __future__ import annotations

import sys

from drone_ml_main.params import PACKAGE_DIR
from drone_ml_main.results.rviz.cli import main
from drone_ml_main.results.rviz.display import Xvfb, free_display, screenshot
from drone_ml_main.results.rviz.images import (camera_panels_have_content, image_has_content, marks_near,
                                               panel_metrics, scene_view_metrics)
from drone_ml_main.results.rviz.replay import BagReplay, PrivateMaster
from drone_ml_main.results.rviz.supervisor import RvizCapture, capture
from drone_ml_main.results.rviz.window import (BOTTOM_DOCK_H, CONFIG_PATH, IMAGE_DISPLAYS, LEFT_PANEL_W, VIEW_PIXELS,
                                               VIEW_REGION, WINDOW_SIZE, orbit_view, panel_regions, view_pixel,
                                               window_state_hex)

__all__ = ["BOTTOM_DOCK_H", "BagReplay", "CONFIG_PATH", "IMAGE_DISPLAYS", "LEFT_PANEL_W", "PACKAGE_DIR",
           "PrivateMaster", "RvizCapture", "VIEW_PIXELS", "VIEW_REGION", "WINDOW_SIZE", "Xvfb",
           "camera_panels_have_content", "capture", "free_display", "image_has_content", "main", "marks_near",
           "orbit_view", "panel_metrics", "panel_regions", "scene_view_metrics", "screenshot", "view_pixel",
           "window_state_hex"]


if __name__ == "__main__":
    sys.exit(main())
