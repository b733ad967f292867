"""The result figures of thesis chapter 6 (6.1-6.6, 6.10, 6.12, 6.14-6.16, 6.28) from a recorded mission bag
(`make plots BAG=... [WINDOW=T0,T1]`).

    python -m drone_ml_main.results.plots OUT/mission.bag [--out OUT/plots] [--matching time|end] [--summary FILE]
                                          [--window T0,T1]

Reads (``rosbag``, no ROS master): /actuate_RL_choice/debug (drone_ml_main/ControlDebug, the control node's
frames: targ_LOC, commands, PID_state, h_avg, the position it used and its noise), /gazebo/model_states (true cube
poses), /RL_episode_status (drone_ml_main/EpisodeStatus: reset_done true_targets, reached events),
/mavros/local_position/pose (FCU estimate), /uav_sim_bridge/ground_truth/odom (true pose) and, when the mission
recorded them, the camera images (results/camera_frames.py); the names of a mission in the root namespace, or in
the one its debug stream is found in (mission.launch ns:=m1: /m1/actuate_RL_choice/debug, ...; Gazebo's stay
global). Time axis: simulated (ROS) time of the run, s.

Figures written into OUT/plots (default: the bag's folder / plots), each a fixed-size PNG:
    fig6_1_targets_xy.png      predicted targ_LOC x and y of each target vs the true cube positions (dotted), with the
                               UAV x and y below each (thesis figure 6.1)
    fig6_2_workspace.png       top-down workspace: true and estimated trajectory, true targets as 1 m squares,
                               maximum-error ellipses (figure 6.2)
    fig6_3_error.png           localization error in x (-.-) and y (...) of each target over time (figure 6.3)
    fig6_4_x_command.png       x guidance: PID_state x (camera y) vs camera_x_targ, and the commanded vx (figure 6.4)
    fig6_5_y_yaw_command.png   y / yaw guidance: PID_state y (camera x) vs 0 and vy; heading to the target (visual
                               bearing, memory-guidance yaw error) vs 0 and yaw_rate (figure 6.5)
    fig6_6_z_command.png       z guidance: h_avg vs h_avg_des, the true height, and the commanded vz (figure 6.6)
    fig6_10_snapshots.png      top-down snapshots (panels a, b, ... row by row, 3 a row): at the start of the test
                               (the end of the scan; the first frame when there was none) and at each "reached"
                               status: the UAV's true path so far, its position and heading, the filled targ_LOC
                               rows of that moment (a line to the cube each is matched to) and the true cubes,
                               the ones reached so far in this episode filled (figure 6.10)
    fig6_10_frames/            only for a bag recorded with images (`make mission RECORD_IMAGES=1`): at each
                               snapshot time the last frontal image, U-Net mask and contour image, as
                               <panel>_<what>.png (rgb, mask, contour)
    fig6_12_error_ellipses.png maximum-error ellipses (a) from the start until the targets are located (the last
                               change of the row -> cube matching: a reallocation, or a target's first row) and
                               (b) after it (figure 6.12)
    fig6_14_noise_hist.png     only for noisy runs: x and y position-noise histograms [%] with the analytic normal
                               curve N(0, sigma) (figure 6.14)
    fig6_28_y_yaw_window.png   only with ``--window T0,T1``: figure 6.5 over the frames from T0 to T1 s (figure 6.28,
                               thesis "from 100 s to 120 s"); T1 > T0, both within the run's frames
    index.json                 the figures written (names, thesis figure, title), the matching used, the snapshot
                               times, the time the targets were located and the window

Target numbering and colours (thesis 6.1.2): target n is the cube ``target_{n-1}``, the order the reset moves them;
1 red, 2 blue, 3 green, 4 magenta, 5 black, the same in every figure.

Matching targ_LOC rows to cubes: the allocation algorithm may move a target to another row (thesis 6.1.4), so a row
is not a target. ``--matching time`` (default): at every frame the filled rows are matched one to one to the true
cubes of that moment (minimum total distance, exhaustive over the <= 5! assignments); a target's estimate is the row
matched to it then, and a change of row is drawn as a "targ_LOC row switch" mark. ``--matching end``: the rows are
matched once, to the cubes at the last frame, and kept for the whole run (the thesis's row-coloured curves, where a
switch shows as a jump). Errors (6.2, 6.3) are estimate - truth under the chosen matching.

Ellipses (6.2): centred on the true cube, semi-axis along x = max |error x| and along y = max |error y| over the
run (so the ellipse's bounding box holds every estimate of that target; thesis: "width and height are maximum errors").
6.12 draws the same ellipses over the frames before the located time and over those from it on; with ``--matching
end`` a reallocated row counts against its end cube before the reallocation too, the thesis's row-coloured view in
which panel (a)'s ellipses are large.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import matplotlib
import numpy as np


matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Ellipse, Patch, Rectangle  # noqa: E402

from drone_ml_main.names import VehicleNames, mission_namespace, resolve_in  # noqa: E402
from drone_ml_main.protocol import (DEBUG_TOPIC, GROUND_TRUTH_TOPIC, N_TARGETS, RESULT_REACHED,  # noqa: E402
                                    RESULT_RESET_DONE, RESULT_SCAN_DONE, STATUS_TOPIC)
from drone_ml_main.protocol_messages import debug_record, status_record  # noqa: E402
from drone_ml_main.results.camera_frames import save_frames  # noqa: E402
from drone_ml_main.results.matching import match_rows, position_rows  # noqa: E402


TARGET_COLOURS: Tuple[str, ...] = ("red", "blue", "green", "magenta", "black")
"""Thesis 6.1.2: target 1 red, 2 blue, 3 green, 4 magenta, 5 black."""
FIGSIZE = (12.0, 9.0)  # in
DPI = 100
IMAGE_SIZE = (int(FIGSIZE[0] * DPI), int(FIGSIZE[1] * DPI))
"""(width, height) in pixels of every figure."""


def mission_topics(ns: str = "") -> Dict[str, str]:
    """kind (debug, models, status, pose, odom) -> the topic a bag of a mission flown in namespace ``ns`` holds it
    under (tools/mission.py, mission.launch ns; "" the root); Gazebo's model states stay global."""
    return {"debug": resolve_in(DEBUG_TOPIC, ns), "models": "/gazebo/model_states",
            "status": resolve_in(STATUS_TOPIC, ns), "odom": resolve_in(GROUND_TRUTH_TOPIC, ns),
            "pose": resolve_in(VehicleNames().mavros("local_position/pose"), ns)}


FIGURES: Tuple[Tuple[str, str, str], ...] = (
    ("6.1", "fig6_1_targets_xy.png", "Predicted vs true target position (x, y)"),
    ("6.2", "fig6_2_workspace.png", "Top-down workspace"),
    ("6.3", "fig6_3_error.png", "Target localization error"),
    ("6.4", "fig6_4_x_command.png", "x command"),
    ("6.5", "fig6_5_y_yaw_command.png", "y and yaw rate commands"),
    ("6.6", "fig6_6_z_command.png", "z command"),
    ("6.10", "fig6_10_snapshots.png", "Top-down snapshots at the start and at each target reached"),
    ("6.12", "fig6_12_error_ellipses.png", "Maximum position errors before and after the targets are located"),
    ("6.14", "fig6_14_noise_hist.png", "Position noise histograms"),
    ("6.15", "fig6_15_noisy_position.png", "UAV position with the noise added, and without"),
    ("6.16", "fig6_16_noise_ratio.png", "Ratio of the noisy to the ideal UAV position"),
    ("6.28", "fig6_28_y_yaw_window.png", "y and yaw rate commands over a time window"),
)
NOISE_FIGURES: Tuple[str, ...] = ("6.14", "6.15", "6.16")  # only for a run with position noise
FIGURE_FILES: Dict[str, str] = {fig: name for fig, name, _ in FIGURES}
FRAMES_DIR = "fig6_10_frames"  # the snapshots' camera images, next to the 6.10 figure

_PHASE_COLOURS = {"reset": "#d9d9d9", "scan": "#fff2b3", "chase": "#e0f0ff", "hover": "#e6ffe6", "done": "#f2e0ff"}


def _defaults() -> Dict[str, float]:
    """camera_x_targ, h_avg_des and the workspace limits from config/Iris_param.yaml (thesis values as fallback)."""
    values = {"camera_x_targ": 1.6, "h_avg_des": 3.5, "x_min": -2.0, "x_max": 22.0, "y_min": -10.0, "y_max": 15.0,
              "targ_LOC_toll": 2.0}
    try:
        from drone_ml_main import params as _params
        catalogue = _params.load_params()
        for key in values:
            if key in catalogue:
                values[key] = float(catalogue[key])
    except Exception:  # noqa: BLE001 - plotting must not depend on the yaml being there
        pass
    return values


# --- data -----------------------------------------------------------------------------------------------------


@dataclass
class MissionData:
    """What the figures need from one bag, as arrays (time: simulated s)."""

    bag: Path
    debug: List[Dict[str, Any]]
    pose_t: np.ndarray                 # (P,)
    pose_xyz: np.ndarray               # (P, 3) FCU estimate, map ENU, m
    truth_t: np.ndarray                # (Q,)
    truth_xyz: np.ndarray              # (Q, 3) true pose, m
    targets_t: np.ndarray              # (M,) times of true cube positions (model_states, reset_done)
    targets_xy: np.ndarray             # (M, 5, 2) true cube positions, nan where unknown
    status: List[Dict[str, Any]]
    summary: Optional[Dict[str, Any]] = None

    @property
    def debug_t(self) -> np.ndarray:
        return np.array([float(d["t"]) for d in self.debug], dtype=float)


def _target_index(name: str) -> int:
    if name.startswith("target_"):
        try:
            return int(name[len("target_"):])
        except ValueError:
            return -1
    return -1


def load_bag(path: Any, summary_path: Optional[Any] = None) -> MissionData:
    """Read a mission bag. FileNotFoundError: no such bag; ValueError: not a bag, or no control-node debug data."""
    bag_path = Path(path)
    if not bag_path.is_file():
        raise FileNotFoundError(f"no mission bag at {bag_path}")
    if bag_path.stat().st_size == 0:
        raise ValueError(f"mission bag {bag_path} is empty (0 bytes)")
    import rosbag  # Debian's rosbag; imported here so `--help` works without ROS

    debug: List[Dict[str, Any]] = []
    status: List[Dict[str, Any]] = []
    pose_t, pose_xyz, truth_t, truth_xyz = [], [], [], []
    targ_events: List[Tuple[float, np.ndarray]] = []
    try:
        bag = rosbag.Bag(str(bag_path))
    except Exception as exc:  # rosbag.ROSBagException, ROSBagUnindexedException, ...
        raise ValueError(f"cannot read {bag_path} as a rosbag: {exc}") from exc
    with bag:
        try:  # the mission's namespace: where its control node's debug stream is
            topics = mission_topics(mission_namespace(bag.get_type_and_topic_info().topics))
        except ValueError as exc:
            raise ValueError(f"mission bag {bag_path}: {exc}: nothing to plot (was the control node running while "
                             f"it recorded?)") from exc
        for topic, msg, stamp in bag.read_messages(topics=list(topics.values())):
            if topic == topics["debug"]:
                debug.append(debug_record(msg))
            elif topic == topics["status"]:
                s = status_record(msg)
                status.append(s)
                if s["result"] == RESULT_RESET_DONE and s.get("true_targets"):
                    xy = np.full((N_TARGETS, 2), np.nan)
                    for i, p in enumerate(s["true_targets"][:N_TARGETS]):
                        xy[i] = p[:2]
                    targ_events.append((float(s["t"]), xy))
            elif topic == topics["models"]:
                xy = np.full((N_TARGETS, 2), np.nan)
                for name, pose in zip(msg.name, msg.pose):
                    i = _target_index(name)
                    if 0 <= i < N_TARGETS:
                        xy[i] = (pose.position.x, pose.position.y)
                if np.any(np.isfinite(xy)):
                    targ_events.append((stamp.to_sec(), xy))
            elif topic == topics["pose"]:
                p = msg.pose.position
                pose_t.append(msg.header.stamp.to_sec() or stamp.to_sec())
                pose_xyz.append((p.x, p.y, p.z))
            elif topic == topics["odom"]:
                p = msg.pose.pose.position
                truth_t.append(msg.header.stamp.to_sec() or stamp.to_sec())
                truth_xyz.append((p.x, p.y, p.z))
    if not debug:
        raise ValueError(f"mission bag {bag_path} has no {topics['debug']} messages: nothing to plot "
                         f"(was the control node running while it recorded?)")
    debug.sort(key=lambda d: float(d["t"]))
    status.sort(key=lambda s: float(s.get("t", 0.0)))
    targ_events.sort(key=lambda e: e[0])
    summary = None
    candidate = Path(summary_path) if summary_path is not None else bag_path.parent / "summary.json"
    if candidate.is_file():
        try:
            summary = json.loads(candidate.read_text())
        except ValueError:
            summary = None

    def arr(values: List, width: int) -> np.ndarray:
        return np.asarray(values, dtype=float).reshape(-1, width) if values else np.zeros((0, width))

    return MissionData(
        bag=bag_path, debug=debug,
        pose_t=np.asarray(pose_t, dtype=float), pose_xyz=arr(pose_xyz, 3),
        truth_t=np.asarray(truth_t, dtype=float), truth_xyz=arr(truth_xyz, 3),
        targets_t=np.array([e[0] for e in targ_events], dtype=float),
        targets_xy=(np.stack([e[1] for e in targ_events]) if targ_events else np.zeros((0, N_TARGETS, 2))),
        status=status, summary=summary)


def true_targets_at(data: MissionData, t: np.ndarray) -> np.ndarray:
    """(len(t), 5, 2) true cube positions at times t: the last known one at or before t (the first one before it)."""
    t = np.asarray(t, dtype=float)
    out = np.full((t.size, N_TARGETS, 2), np.nan)
    if data.targets_t.size == 0:
        return out
    # Hold each cube's last finite value forward in the event list.
    held = data.targets_xy.copy()
    for k in range(1, held.shape[0]):
        missing = ~np.isfinite(held[k])
        held[k][missing] = held[k - 1][missing]
    idx = np.searchsorted(data.targets_t, t, side="right") - 1
    idx = np.clip(idx, 0, held.shape[0] - 1)
    return held[idx]


@dataclass
class TargetSeries:
    """Per-frame estimates of the 5 targets under one matching."""

    t: np.ndarray                       # (K,) frame times, s
    targ_LOC: np.ndarray                # (K, 5, 2) raw rows
    truth: np.ndarray                   # (K, 5, 2) true cube positions
    rows: np.ndarray                    # (K, 5) int: row matched to target k at frame i, -1 none
    estimate: np.ndarray                # (K, 5, 2) targ_LOC[rows], nan where none
    end_rows: List[int]                 # row matched to each target at the last frame
    switches: List[Tuple[float, int, int, int]] = field(default_factory=list)  # (t, target, from row, to row)
    matching: str = "time"
    located_t: np.ndarray = field(default_factory=lambda: np.full(N_TARGETS, np.nan))  # first row per target, s

    @property
    def error(self) -> np.ndarray:
        """(K, 5, 2) estimate - truth, m."""
        return self.estimate - self.truth


def target_series(data: MissionData, matching: str = "time") -> TargetSeries:
    """targ_LOC per frame matched to the true cubes (see the module docstring for ``matching``)."""
    if matching not in ("time", "end"):
        raise ValueError(f"matching must be 'time' or 'end', got {matching!r}")
    t = data.debug_t
    loc = np.full((t.size, N_TARGETS, 2), np.nan)
    for i, d in enumerate(data.debug):
        rows = np.asarray(d.get("targ_LOC") or [], dtype=float).reshape(-1, 2)[:N_TARGETS]
        loc[i, :rows.shape[0]] = rows
    truth = true_targets_at(data, t)
    cache: Dict[bytes, List[int]] = {}
    per_time = np.full((t.size, N_TARGETS), -1, dtype=int)
    for i in range(t.size):
        key = np.nan_to_num(loc[i]).tobytes() + np.nan_to_num(truth[i], nan=1e9).tobytes()
        if key not in cache:
            cache[key] = match_rows(np.nan_to_num(loc[i]), truth[i])
        per_time[i] = cache[key]
    end_rows = [int(r) for r in per_time[-1]] if t.size else [-1] * N_TARGETS
    if matching == "end":
        rows = np.tile(np.array(end_rows, dtype=int), (t.size, 1))
        for i in range(t.size):  # a row that is empty at frame i holds no estimate then
            filled = position_rows(np.nan_to_num(loc[i]))
            rows[i] = [r if r >= 0 and filled[r] else -1 for r in rows[i]]
    else:
        rows = per_time
    estimate = np.full((t.size, N_TARGETS, 2), np.nan)
    for k in range(N_TARGETS):
        ok = rows[:, k] >= 0
        estimate[ok, k] = loc[np.flatnonzero(ok), rows[ok, k]]
    switches: List[Tuple[float, int, int, int]] = []
    located_t = np.full(N_TARGETS, np.nan)
    for k in range(N_TARGETS):
        last = -1
        for i in range(t.size):
            r = int(per_time[i, k])
            if r >= 0:
                if last >= 0 and r != last:
                    switches.append((float(t[i]), k, last, r))
                elif last < 0:
                    located_t[k] = t[i]
                last = r
    return TargetSeries(t=t, targ_LOC=loc, truth=truth, rows=rows, estimate=estimate, end_rows=end_rows,
                        switches=sorted(switches), matching=matching, located_t=located_t)


def located_time(series: TargetSeries) -> Optional[float]:
    """When the targets are located (figure 6.12's split, s): the last change of the per-frame row -> cube
    matching, a reallocation (``series.switches``) or a target's first row; None when no target was ever located."""
    times = [t for t, _, _, _ in series.switches] + [float(t) for t in series.located_t if np.isfinite(t)]
    return max(times) if times else None


def max_errors(series: TargetSeries, frames: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(5, 2) centres and (5, 2) semi-axes of the maximum-error ellipses over the ``frames`` (bool (K,)).

    A target's centre is its true position at the last of the frames (the cubes move at a reset: frames with
    another true position do not count), its semi-axes max |error x| and max |error y| over the frames with an
    estimate; nan where the target has no true position or no estimate there.
    """
    frames = np.asarray(frames, dtype=bool)
    centres = np.full((N_TARGETS, 2), np.nan)
    axes = np.full((N_TARGETS, 2), np.nan)
    for k in range(N_TARGETS):
        known = np.flatnonzero(frames & np.all(np.isfinite(series.truth[:, k]), axis=1))
        if not known.size:
            continue
        centres[k] = series.truth[known[-1], k]
        same = known[np.all(np.abs(series.truth[known, k] - centres[k]) < 1e-6, axis=1)]
        err = np.abs(series.error[same, k])
        err = err[np.all(np.isfinite(err), axis=1)]
        if err.size:
            axes[k] = err.max(axis=0)
    return centres, axes


def _debug_array(data: MissionData, key: str, width: int) -> np.ndarray:
    """(K, width) float array of a debug field; nan where it is null/missing."""
    out = np.full((len(data.debug), width), np.nan)
    for i, d in enumerate(data.debug):
        v = d.get(key)
        if v is None:
            continue
        v = np.asarray(v, dtype=float).ravel()
        n = min(width, v.size)
        out[i, :n] = v[:n]
    return out


def memory_yaw_error(data: MissionData) -> np.ndarray:
    """(K,) rad: wrap(atan2(target - uav) - yaw) on frames guided by memory (memory_yaw/forward), nan elsewhere."""
    out = np.full(len(data.debug), np.nan)
    for i, d in enumerate(data.debug):
        if d.get("mode") not in ("memory_yaw", "memory_forward"):
            continue
        k, loc, uav, yaw = d.get("target", -1), d.get("targ_LOC"), d.get("uav"), d.get("yaw")
        if k is None or k < 0 or not loc or uav is None or yaw is None or k >= len(loc):
            continue
        tx, ty = loc[k][:2]
        if not position_rows(np.array([[tx, ty]]))[0]:
            continue
        des = math.atan2(ty - uav[1], tx - uav[0])
        out[i] = (des - yaw + math.pi) % (2.0 * math.pi) - math.pi
    return out


def noise_samples(data: MissionData) -> np.ndarray:
    """(K, 2) the position-noise samples [dx, dy] (m) of the frames, as the control node logged them."""
    return _debug_array(data, "noise", 2)


def has_noise(data: MissionData) -> bool:
    n = noise_samples(data)
    return bool(np.any(np.abs(n[np.isfinite(n)]) > 0.0))


def summary_sigma(data: MissionData) -> Optional[float]:
    if not data.summary:
        return None
    try:
        s = float(data.summary.get("noise_sigma"))
    except (TypeError, ValueError):
        return None
    return s if s > 0.0 else None


# --- figure helpers -------------------------------------------------------------------------------------------


def _new_figure(nrows: int, title: str, sharex: bool = True, **kw: Any):
    fig, axes = plt.subplots(nrows, 1, figsize=FIGSIZE, dpi=DPI, sharex=sharex, layout="constrained", **kw)
    fig.suptitle(title, fontsize=13)
    return fig, np.atleast_1d(axes)


def _legend(ax, **kw: Any) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        ax.plot([], [], " ", label="(no data)")
    ax.legend(loc=kw.pop("loc", "upper left"), bbox_to_anchor=kw.pop("bbox_to_anchor", (1.005, 1.0)),
              fontsize=kw.pop("fontsize", 8), framealpha=0.9, **kw)


def _finish(ax, ylabel: str, xlabel: Optional[str] = None) -> None:
    """Axis labels, a light grid and the legend of one panel."""
    ax.set_ylabel(ylabel)
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    ax.grid(alpha=0.3)
    _legend(ax)


def _shade_phases(ax, data: MissionData, label: bool = False) -> None:
    """Background bands for the control-node phases (reset, scan, chase, ...)."""
    t = data.debug_t
    if t.size < 2:
        return
    phases = [d.get("phase") for d in data.debug]
    start, done = 0, set()
    for i in range(1, t.size + 1):
        if i == t.size or phases[i] != phases[start]:
            ph = phases[start]
            colour = _PHASE_COLOURS.get(ph)
            if colour is not None:
                end = t[i] if i < t.size else t[-1]
                ax.axvspan(t[start], end, color=colour, alpha=0.5, lw=0, zorder=0,
                           label=(f"phase: {ph}" if label and ph not in done else None))
                done.add(ph)
            start = i


def _reached_target(series: Optional[TargetSeries], t: float, row: int) -> int:
    """The target (cube index) the targ_LOC ``row`` held at time t under the series' matching; the row itself
    when there is no series (the row index is what RL_episode_status reports)."""
    if series is None or series.t.size == 0:
        return row
    i = min(int(np.searchsorted(series.t, t)), series.t.size - 1)
    hits = np.flatnonzero(series.rows[i] == row)
    return int(hits[0]) if hits.size else -1


def _mark_reached(ax, data: MissionData, series: Optional[TargetSeries] = None, label: bool = True) -> None:
    """Dotted vertical lines at the "reached" events, in the colour of the target reached."""
    first = True
    for s in data.status:
        if s.get("result") == RESULT_REACHED and s.get("t") is not None:
            row = s.get("target", -1)
            k = _reached_target(series, float(s["t"]), row) if isinstance(row, int) and row >= 0 else -1
            colour = TARGET_COLOURS[k] if 0 <= k < N_TARGETS else "grey"
            ax.axvline(float(s["t"]), color=colour, lw=1.0, ls=(0, (1, 2)), alpha=0.9,
                       label=("target reached (target colour)" if label and first else None))
            first = False


def _save(fig, out_dir: Path, name: str) -> Path:
    path = out_dir / name
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _xlim(axes, data: MissionData) -> None:
    t = data.debug_t
    if t.size >= 2 and t[-1] > t[0]:
        for ax in axes:
            ax.set_xlim(t[0], t[-1])


# --- the figures ----------------------------------------------------------------------------------------------


def plot_targets_xy(data: MissionData, series: TargetSeries, out_dir: Path) -> Path:
    """Figure 6.1: predicted (solid) and true (dotted) target x and y over time, the UAV x and y below each."""
    fig, axes = _new_figure(4, f"Fig. 6.1 - predicted vs true target position, local x and y "
                               f"(matching rows to cubes: {series.matching})",
                            gridspec_kw={"height_ratios": [3, 1.3, 3, 1.3]})
    for axis, (ax_t, ax_u) in enumerate(((axes[0], axes[1]), (axes[2], axes[3]))):
        name = "xy"[axis]
        for k in range(N_TARGETS):
            c = TARGET_COLOURS[k]
            ax_t.plot(series.t, series.estimate[:, k, axis], "-", color=c, lw=1.4,
                      label=f"predicted target {k + 1} {name} [m]")
            ax_t.plot(series.t, series.truth[:, k, axis], ":", color=c, lw=1.6,
                      label=f"actual target {k + 1} {name} [m]")
        for ts, k, r0, r1 in series.switches:
            i = min(int(np.searchsorted(series.t, ts)), series.t.size - 1)
            ax_t.plot([ts], [series.targ_LOC[i, r1, axis]], "x", color=TARGET_COLOURS[k], ms=8, mew=2)
        if series.switches:
            ax_t.plot([], [], "x", color="dimgrey", ms=8, mew=2, label="targ_LOC row switch (6.1.4)")
        ax_t.set_ylabel(f"{name} local [m]")
        ax_t.set_title(f"targets: {name} local coordinate", fontsize=10)
        ax_t.grid(alpha=0.3)
        _legend(ax_t, ncol=1)
        _plot_uav_axis(ax_u, data, axis)
    axes[-1].set_xlabel("ROS time [s]")
    _xlim(axes, data)
    return _save(fig, out_dir, FIGURE_FILES["6.1"])


def _plot_uav_axis(ax, data: MissionData, axis: int) -> None:
    name = "xy"[axis]
    if data.truth_t.size:
        ax.plot(data.truth_t, data.truth_xyz[:, axis], "-", color="black", lw=1.4, label=f"UAV {name} (true) [m]")
    if data.pose_t.size:
        ax.plot(data.pose_t, data.pose_xyz[:, axis], "--", color="tab:orange", lw=1.0,
                label=f"UAV {name} (FCU estimate) [m]")
    if has_noise(data):
        uav = _debug_array(data, "uav", 3)
        ax.plot(data.debug_t, uav[:, axis], "-", color="tab:grey", lw=0.6, alpha=0.7,
                label=f"UAV {name} used by control (+ noise) [m]")
    _finish(ax, f"UAV {name} [m]")


def plot_workspace(data: MissionData, series: TargetSeries, out_dir: Path, limits: Dict[str, float]) -> Path:
    """Figure 6.2: top-down workspace, trajectory, true targets (1 m squares) and maximum-error ellipses."""
    fig, axes = _new_figure(1, "Fig. 6.2 - top-down workspace: trajectory, targets, maximum localization errors",
                            sharex=False)
    ax = axes[0]
    _workspace_axes(ax, limits)
    _draw_trajectory(ax, data, -math.inf, math.inf)
    _draw_error_ellipses(ax, series, np.ones(series.t.size, dtype=bool))
    _finish(ax, "y local [m]", xlabel="x local [m]")
    return _save(fig, out_dir, FIGURE_FILES["6.2"])


def _draw_trajectory(ax, data: MissionData, t0: float, t1: float, fcu: bool = True) -> None:
    """The UAV's x, y from t0 to t1 (s): true (--), FCU estimate and, in a noisy run, what the control used."""
    true = (data.truth_t >= t0) & (data.truth_t <= t1)
    if np.any(true):
        ax.plot(data.truth_xyz[true, 0], data.truth_xyz[true, 1], "--", color="black", lw=1.3,
                label="UAV trajectory (true)")
    est = (data.pose_t >= t0) & (data.pose_t <= t1)
    if fcu and np.any(est):
        ax.plot(data.pose_xyz[est, 0], data.pose_xyz[est, 1], "-", color="tab:orange", lw=0.9, alpha=0.8,
                label="UAV trajectory (FCU estimate)")
    if fcu and has_noise(data):
        used = (data.debug_t >= t0) & (data.debug_t <= t1)
        uav = _debug_array(data, "uav", 3)[used]
        ax.plot(uav[:, 0], uav[:, 1], ".", color="tab:grey", ms=1.5, alpha=0.5,
                label="UAV position used by control (+ noise)")


def _workspace_axes(ax, limits: Dict[str, float], label: bool = True) -> None:
    """The workspace limits as a grey box, the view 1 m around them, equal scales."""
    x0, x1, y0, y1 = limits["x_min"], limits["x_max"], limits["y_min"], limits["y_max"]
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="grey", lw=1.2, ls="-",
                           label=("workspace limits" if label else None)))
    ax.set_xlim(x0 - 1.0, x1 + 1.0)
    ax.set_ylim(y0 - 1.0, y1 + 1.0)
    ax.set_aspect("equal")


def _draw_error_ellipses(ax, series: TargetSeries, frames: np.ndarray, square_labels: bool = True) -> None:
    """True targets as 1 m squares (one legend entry each, or one for all), the maximum-error ellipses over
    ``frames`` (:func:`max_errors`) and the last estimate among them (+)."""
    centres, semi = max_errors(series, frames)
    for k in range(N_TARGETS):
        c = TARGET_COLOURS[k]
        tx, ty = centres[k]
        if not np.all(np.isfinite(centres[k])):
            continue
        ax.add_patch(Rectangle((tx - 0.5, ty - 0.5), 1.0, 1.0, fc=c, ec=c, alpha=0.55,
                               label=(f"target {k + 1} (true, 1 m)" if square_labels else None)))
        ax.annotate(str(k + 1), (tx, ty), xytext=(8, 8), textcoords="offset points", color=c, fontsize=10,
                    fontweight="bold")
        if not np.all(np.isfinite(semi[k])):
            continue
        mx, my = semi[k]
        ax.add_patch(Ellipse((tx, ty), width=max(2 * mx, 0.02), height=max(2 * my, 0.02), fill=False, ec=c,
                             lw=1.6, label=f"target {k + 1} max error x {mx:.2f} m, y {my:.2f} m"))
        est = series.estimate[np.flatnonzero(frames), k]
        est = est[np.all(np.isfinite(est), axis=1)]
        if est.size:
            ax.plot(est[-1, 0], est[-1, 1], "+", color=c, ms=9, mew=1.5)
    ax.plot([], [], "+", color="dimgrey", ms=9, mew=1.5, label="last targ_LOC estimate")
    if not square_labels:
        ax.add_patch(Rectangle((0.0, 0.0), 0.0, 0.0, fc="dimgrey", ec="dimgrey", alpha=0.55,
                               label="true target (1 m; colours as figure 6.2)"))


def plot_error(data: MissionData, series: TargetSeries, out_dir: Path) -> Path:
    """Figure 6.3: x (-.-) and y (...) localization error of each target over time."""
    fig, axes = _new_figure(2, "Fig. 6.3 - target localization error (targ_LOC - true position)",
                            gridspec_kw={"height_ratios": [3, 1]})
    ax = axes[0]
    e = series.error
    for k in range(N_TARGETS):
        c = TARGET_COLOURS[k]
        ax.plot(series.t, e[:, k, 0], "-.", color=c, lw=1.2, label=f"error on x local target {k + 1} [m]")
        ax.plot(series.t, e[:, k, 1], ":", color=c, lw=1.5, label=f"error on y local target {k + 1} [m]")
    ax.axhline(0.0, color="grey", lw=0.8)
    _mark_reached(ax, data, series)
    _finish(ax, "error [m]")
    ax2 = axes[1]
    with np.errstate(invalid="ignore"):
        norm = np.hypot(e[:, :, 0], e[:, :, 1])
    for k in range(N_TARGETS):
        ax2.plot(series.t, norm[:, k], "-", color=TARGET_COLOURS[k], lw=1.0, label=f"|error| target {k + 1} [m]")
    ax2.set_ylabel("|error| [m]")
    ax2.set_xlabel("ROS time [s]")
    ax2.grid(alpha=0.3)
    _legend(ax2)
    _xlim(axes, data)
    return _save(fig, out_dir, FIGURE_FILES["6.3"])


def plot_x_command(data: MissionData, out_dir: Path, camera_x_targ: float,
                   series: Optional[TargetSeries] = None) -> Path:
    """Figure 6.4: PID_state x (camera y) of the chosen target vs camera_x_targ, and the commanded vx."""
    fig, axes = _new_figure(2, "Fig. 6.4 - x axis guidance (camera frame)")
    t = data.debug_t
    pid = _debug_array(data, "pid_state", 3)
    cmd = _debug_array(data, "cmd", 3)
    ax = axes[0]
    _shade_phases(ax, data, label=True)
    ax.plot(t, pid[:, 0], "-.", color="red", lw=1.3, label="y camera target state (PID_state x) [m]")
    ax.axhline(camera_x_targ, color="black", ls=":", lw=1.5,
               label=f"desired y camera target state (camera_x_targ = {camera_x_targ:g} m)")
    _finish(ax, "camera target state [m]")
    ax = axes[1]
    _shade_phases(ax, data)
    ax.plot(t, cmd[:, 0], "-", color="red", lw=1.3, label="command on x axis vx [m/s]")
    ax.axhline(0.0, color="grey", lw=0.7)
    _mark_reached(ax, data, series)
    _finish(ax, "vx command [m/s]", xlabel="ROS time [s]")
    _xlim(axes, data)
    return _save(fig, out_dir, FIGURE_FILES["6.4"])


def plot_y_yaw_command(data: MissionData, out_dir: Path, window: Optional[Tuple[float, float]] = None) -> Path:
    """Figure 6.5: (a) PID_state y (camera x) vs 0 and vy; (b) heading to the target vs 0 and the yaw rate.

    :param window: (T0, T1) s: figure 6.28, the same over the frames from T0 to T1 (:func:`check_window` them).
    """
    figure, title = "6.5", "Fig. 6.5 - (a) y axis and (b) yaw rate guidance (camera frame)"
    if window is not None:
        data = window_data(data, *window)
        figure, title = "6.28", (f"Fig. 6.28 - (a) y axis and (b) yaw rate guidance (camera frame), "
                                 f"{window[0]:g} s to {window[1]:g} s")
    fig, axes = _new_figure(4, title, gridspec_kw={"height_ratios": [1.3, 1, 1.3, 1]})
    t = data.debug_t
    pid = _debug_array(data, "pid_state", 3)
    cmd = _debug_array(data, "cmd", 3)
    modes = np.array([d.get("mode") or "" for d in data.debug])
    ax = axes[0]
    _shade_phases(ax, data, label=True)
    ax.plot(t, pid[:, 1], "--", color="blue", lw=1.3, label="x camera target state (PID_state y) [m]")
    ax.axhline(0.0, color="black", ls=":", lw=1.5, label="desired x camera target state (0 m)")
    _finish(ax, "(a) state [m]")
    ax = axes[1]
    _shade_phases(ax, data)
    ax.plot(t, cmd[:, 1], "-", color="blue", lw=1.3, label="command on y axis vy [m/s]")
    _finish(ax, "(a) vy [m/s]")
    ax = axes[2]
    _shade_phases(ax, data)
    with np.errstate(invalid="ignore"):
        bearing = np.arcsin(np.clip(pid[:, 1] / pid[:, 2], -1.0, 1.0))
    far = modes == "visual_far"
    ax.plot(t, bearing, "--", color="green", lw=1.0, alpha=0.6,
            label="heading camera target state asin(x_cam / dist) [rad]")
    ax.plot(t, np.where(far, bearing, np.nan), "-", color="green", lw=2.2,
            label="  ... while visual far guidance steers yaw [rad]")
    ax.plot(t, memory_yaw_error(data), "-.", color="darkorange", lw=1.5,
            label="memory guidance yaw error (target bearing - yaw) [rad]")
    ax.axhline(0.0, color="black", ls=":", lw=1.5, label="desired heading camera target state (0 rad)")
    _finish(ax, "(b) heading [rad]")
    ax = axes[3]
    _shade_phases(ax, data)
    ax.plot(t, cmd[:, 2], "-", color="green", lw=1.3, label="command in yaw rate [rad/s]")
    _finish(ax, "(b) yaw rate [rad/s]", xlabel="ROS time [s]")
    _xlim(axes, data)
    if window is not None:
        for ax in axes:
            ax.set_xlim(*window)
    return _save(fig, out_dir, FIGURE_FILES[figure])


def plot_z_command(data: MissionData, out_dir: Path, h_avg_des: float) -> Path:
    """Figure 6.6: h_avg (downward camera) vs h_avg_des, the true and FCU height, and the commanded vz."""
    fig, axes = _new_figure(2, "Fig. 6.6 - z axis guidance")
    t = data.debug_t
    h = _debug_array(data, "h_avg", 1)[:, 0]
    vz = _debug_array(data, "vz_cmd", 1)[:, 0]
    ax = axes[0]
    _shade_phases(ax, data, label=True)
    ax.plot(t, h, "--", color="purple", lw=1.4, label="UAV altitude h_avg (downward camera) [m]")
    if data.truth_t.size:
        ax.plot(data.truth_t, data.truth_xyz[:, 2], "-", color="black", lw=1.0, label="UAV height z (true) [m]")
    if data.pose_t.size:
        ax.plot(data.pose_t, data.pose_xyz[:, 2], "-", color="tab:orange", lw=0.8, alpha=0.8,
                label="UAV height z (FCU estimate) [m]")
    ax.axhline(h_avg_des, color="black", ls=":", lw=1.5, label=f"desired altitude h_avg_des = {h_avg_des:g} m")
    _finish(ax, "altitude [m]")
    ax = axes[1]
    _shade_phases(ax, data)
    ax.plot(t, vz, "-", color="purple", lw=1.3, label="command on z axis vz [m/s]")
    ax.axhline(0.0, color="grey", lw=0.7)
    _finish(ax, "vz command [m/s]", xlabel="ROS time [s]")
    _xlim(axes, data)
    return _save(fig, out_dir, FIGURE_FILES["6.6"])


def normal_percent(x: np.ndarray, sigma: float, bin_width: float, mu: float = 0.0) -> np.ndarray:
    """N(mu, sigma) as % of samples per bin of ``bin_width``: 100 * bin_width * pdf(x)."""
    return 100.0 * bin_width * np.exp(-0.5 * ((x - mu) / sigma) ** 2) / (sigma * math.sqrt(2.0 * math.pi))


def plot_noise_hist(data: MissionData, out_dir: Path) -> Path:
    """Figure 6.14: histograms [% of samples] of the x and y position noise with the analytic normal curves."""
    noise = noise_samples(data)
    sigma_cfg = summary_sigma(data)
    fig, axes = plt.subplots(1, 2, figsize=FIGSIZE, dpi=DPI, layout="constrained")
    fig.suptitle("Fig. 6.14 - position noise distributions (thesis 6.2.1)", fontsize=13)
    for axis, ax in enumerate(axes):
        name = "xy"[axis]
        v = noise[:, axis]
        v = v[np.isfinite(v)]
        std = float(np.std(v)) if v.size else 0.0
        span = max(4.0 * max(std, sigma_cfg or 0.0), float(np.max(np.abs(v))) if v.size else 1.0, 1e-3)
        bins = np.linspace(-span, span, 31)
        width = float(bins[1] - bins[0])
        weights = np.full(v.size, 100.0 / max(v.size, 1))
        ax.hist(v, bins=bins, weights=weights, color=("tab:red" if axis == 0 else "tab:blue"), alpha=0.6,
                ec="white", label=f"{name} local noise histogram [%] (n = {v.size})")
        xs = np.linspace(-span, span, 400)
        if std > 0.0:
            ax.plot(xs, normal_percent(xs, std, width, 0.0), "--", color="black", lw=1.8,
                    label=f"analytic normal curve N(0, {std:.3f} m) (sample std) [%]")
        if sigma_cfg is not None:
            ax.plot(xs, normal_percent(xs, sigma_cfg, width, 0.0), ":", color="darkgreen", lw=2.0,
                    label=f"analytic normal curve N(0, {sigma_cfg:g} m) (noise_sigma) [%]")
        ax.set_title(f"{name} local noise: mean {np.mean(v) if v.size else 0.0:+.3f} m, std {std:.3f} m, "
                     f"|d{name}| <= 1 std: {100.0 * np.mean(np.abs(v) <= std) if v.size else 0.0:.1f} %",
                     fontsize=10)
        ax.set_xlabel(f"{name} noise [m]")
        ax.set_ylabel("occurrences [%]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    return _save(fig, out_dir, FIGURE_FILES["6.14"])


def _positions(data: MissionData) -> Tuple[np.ndarray, np.ndarray]:
    """(K, 2) UAV x, y as the control node believed them (with the noise) and (K, 2) without it (m)."""
    noisy = _debug_array(data, "uav", 3)[:, :2]
    return noisy, noisy - noise_samples(data)


def plot_noisy_position(data: MissionData, out_dir: Path) -> Path:
    """Figure 6.15: the UAV's local x and y with the 6.2.1 noise added (what the guidance used) and without."""
    noisy, ideal = _positions(data)
    fig, axes = _new_figure(2, "Fig. 6.15 - UAV position in local coordinates with noise added (thesis 6.2.1)")
    for axis, ax in enumerate(axes):
        name = "xy"[axis]
        ax.plot(data.debug_t, noisy[:, axis], "-", color="tab:red", lw=0.8, label=f"{name} with noise [m]")
        ax.plot(data.debug_t, ideal[:, axis], "-", color="black", lw=1.6, label=f"{name} ideal (FCU estimate) [m]")
        _finish(ax, f"{name} [m]", "time [s]" if axis == 1 else None)
    _xlim(axes, data)
    return _save(fig, out_dir, FIGURE_FILES["6.15"])


def plot_noise_ratio(data: MissionData, out_dir: Path) -> Path:
    """Figure 6.16: noisy / ideal position per axis; left out where the ideal coordinate is within 0.5 m of 0,
    where the ratio says nothing but how small the denominator is."""
    noisy, ideal = _positions(data)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(np.abs(ideal) > 0.5, noisy / ideal, np.nan)
    fig, axes = _new_figure(2, "Fig. 6.16 - ratio of the noisy to the ideal UAV position (|ideal| > 0.5 m)")
    for axis, ax in enumerate(axes):
        name = "xy"[axis]
        ax.plot(data.debug_t, ratio[:, axis], ".", ms=2.5, color=("tab:red" if axis == 0 else "tab:blue"),
                label=f"{name} noisy / {name} ideal [-]")
        ax.axhline(1.0, color="black", lw=1.0, ls="--", label="1 (no noise)")
        _finish(ax, f"{name} ratio [-]", "time [s]" if axis == 1 else None)
    _xlim(axes, data)
    return _save(fig, out_dir, FIGURE_FILES["6.16"])


# --- figures 6.10, 6.12: the test seen from above -----------------------------------------------------------


@dataclass(frozen=True)
class Snapshot:
    """One moment of figure 6.10."""

    t: float                            # s
    event: str                          # "start", "target 3 reached"
    reached: Tuple[int, ...]            # cubes (indices) reached so far in this episode, in order


def snapshots(data: MissionData, series: TargetSeries) -> List[Snapshot]:
    """Figure 6.10's moments: the start of the test and each "reached" status.

    The start is the end of the first scan (its scan_done status: the UAV is still and the targets are located,
    thesis 6.1.3 on 6.10a), the first frame when the bag has no scan_done. A reach names the cube its targ_LOC row
    held then (:func:`_reached_target`); the reached cubes start anew at each reset_done.
    """
    scans = [float(s["t"]) for s in data.status if s.get("result") == RESULT_SCAN_DONE and s.get("t") is not None]
    shots = [Snapshot(scans[0] if scans else float(data.debug_t[0]), "start", ())]
    reached: List[int] = []
    for s in data.status:
        if s.get("t") is None:
            continue
        if s.get("result") == RESULT_RESET_DONE:
            reached = []
        elif s.get("result") == RESULT_REACHED:
            row = s.get("target", -1)
            k = _reached_target(series, float(s["t"]), row) if isinstance(row, int) and row >= 0 else -1
            if k >= 0 and k not in reached:
                reached.append(k)
            shots.append(Snapshot(float(s["t"]), f"target {k + 1} reached" if k >= 0 else "target reached",
                                  tuple(reached)))
    return sorted(shots, key=lambda shot: shot.t)


def panel_names(n: int) -> List[str]:
    """The panels' names a, b, c, ... (then 27, 28, ... past z)."""
    return [chr(ord("a") + j) if j < 26 else str(j + 1) for j in range(n)]


def _frame_at(t: np.ndarray, when: float) -> int:
    """The last frame at or before ``when`` (the first frame when none is)."""
    return int(np.clip(np.searchsorted(t, when, side="right") - 1, 0, max(t.size - 1, 0)))


def _uav_at(data: MissionData, i: int, when: float) -> Tuple[float, float, Optional[float]]:
    """UAV x, y (m: the true pose at ``when``, else the debug frame's) and yaw (rad, the frame's; None unknown)."""
    d = data.debug[i]
    yaw = d.get("yaw")
    if data.truth_t.size and data.truth_t[0] <= when:
        j = int(np.searchsorted(data.truth_t, when, side="right") - 1)
        x, y = data.truth_xyz[j, :2]
    else:
        x, y = (d.get("uav") or [np.nan, np.nan])[:2]
    return float(x), float(y), (float(yaw) if yaw is not None else None)


def _draw_snapshot(ax, data: MissionData, series: TargetSeries, shot: Snapshot, limits: Dict[str, float]) -> None:
    """One panel of figure 6.10 (see the module docstring)."""
    i = _frame_at(series.t, shot.t)
    _workspace_axes(ax, limits)
    _draw_trajectory(ax, data, -math.inf, shot.t, fcu=False)
    truth = series.truth[i]
    for k in range(N_TARGETS):
        if np.all(np.isfinite(truth[k])):
            c = TARGET_COLOURS[k]
            ax.add_patch(Rectangle((truth[k, 0] - 0.5, truth[k, 1] - 0.5), 1.0, 1.0, fc=c, ec=c, lw=1.2,
                                   alpha=(0.85 if k in shot.reached else 0.2)))
            ax.annotate(str(k + 1), tuple(truth[k]), xytext=(6, 6), textcoords="offset points", color=c,
                        fontsize=8, fontweight="bold")
    target_of_row = {int(r): k for k, r in enumerate(series.rows[i]) if r >= 0}
    loc = series.targ_LOC[i]
    for r in np.flatnonzero(position_rows(np.nan_to_num(loc))):
        k = target_of_row.get(int(r), -1)
        c = TARGET_COLOURS[k] if k >= 0 else "grey"
        ax.plot(loc[r, 0], loc[r, 1], "x", color=c, ms=7, mew=1.8)
        if k >= 0 and np.all(np.isfinite(truth[k])):
            ax.plot([loc[r, 0], truth[k, 0]], [loc[r, 1], truth[k, 1]], "-", color=c, lw=0.8)
    x, y, yaw = _uav_at(data, i, shot.t)
    ax.plot(x, y, "o", color="black", ms=5)
    if yaw is not None and np.isfinite(x) and np.isfinite(y):
        ax.annotate("", xy=(x + 2.5 * math.cos(yaw), y + 2.5 * math.sin(yaw)), xytext=(x, y),
                    arrowprops={"arrowstyle": "->", "color": "black", "lw": 1.5})
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)


def plot_snapshots(data: MissionData, series: TargetSeries, out_dir: Path, limits: Dict[str, float],
                   shots: Optional[List[Snapshot]] = None) -> Path:
    """Figure 6.10: top-down snapshots at the start and at each target reached, 3 panels a row (a, b, c / d, ...)."""
    shots = snapshots(data, series) if shots is None else shots
    ncols = min(3, len(shots))
    nrows = -(-len(shots) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=FIGSIZE, dpi=DPI, layout="constrained", squeeze=False)
    fig.suptitle("Fig. 6.10 - top-down snapshots at the start and at each target reached "
                 "(targets 1-5: red, blue, green, magenta, black)", fontsize=12)
    for j, (ax, shot, name) in enumerate(zip(axes.flat, shots, panel_names(len(shots)))):
        _draw_snapshot(ax, data, series, shot, limits)
        ax.set_title(f"({name}) t = {shot.t:.1f} s: {shot.event}", fontsize=9)
        if j % ncols == 0:
            ax.set_ylabel("y local [m]", fontsize=8)
        if j + ncols >= len(shots):
            ax.set_xlabel("x local [m]", fontsize=8)
    for ax in list(axes.flat)[len(shots):]:
        ax.set_axis_off()
    handles = [Line2D([], [], ls="--", color="black", lw=1.3, label="UAV path so far (true)"),
               Line2D([], [], marker="o", ls="-", color="black", ms=5, label="UAV and its heading (arrow)"),
               Line2D([], [], marker="x", ls="-", color="dimgrey", ms=7, mew=1.8, lw=0.8,
                      label="targ_LOC row, a line to its matched target"),
               Patch(fc="dimgrey", ec="dimgrey", alpha=0.2, label="true target (1 m)"),
               Patch(fc="dimgrey", ec="dimgrey", alpha=0.85, label="true target, reached"),
               Patch(fill=False, ec="grey", label="workspace limits")]
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=8)
    return _save(fig, out_dir, FIGURE_FILES["6.10"])


def plot_error_ellipses(data: MissionData, series: TargetSeries, out_dir: Path, limits: Dict[str, float]) -> Path:
    """Figure 6.12: maximum-error ellipses (a) until the targets are located (:func:`located_time`), (b) after."""
    t_loc = located_time(series)
    t = series.t
    split = t_loc if t_loc is not None else math.inf
    fig, axes = plt.subplots(1, 2, figsize=FIGSIZE, dpi=DPI, layout="constrained", sharey=True)
    fig.suptitle("Fig. 6.12 - maximum target position errors before and after the targets are located "
                 f"(matching rows to cubes: {series.matching})", fontsize=12)
    where = f"{t_loc:.1f} s" if t_loc is not None else "never"
    panels = ((t < split, "(a) until the targets are located", t[0], min(split, t[-1])),
              (t >= split, "(b) after the targets are located", min(split, t[-1]), t[-1]))
    for ax, (frames, what, t0, t1) in zip(axes, panels):
        _workspace_axes(ax, limits)
        if np.any(frames):
            _draw_trajectory(ax, data, t0, t1)
        _draw_error_ellipses(ax, series, frames, square_labels=False)
        ax.set_title(f"{what} ({where}): {int(np.sum(frames))} frames"
                     + (f", {t0:.1f} s - {t1:.1f} s" if np.any(frames) else ""), fontsize=10)
        ax.set_xlabel("x local [m]")
        ax.grid(alpha=0.3)
        _legend(ax, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2, fontsize=7)
    axes[0].set_ylabel("y local [m]")
    return _save(fig, out_dir, FIGURE_FILES["6.12"])


# --- figure 6.28: the y / yaw commands over a window ----------------------------------------------------------


def parse_window(text: str) -> Tuple[float, float]:
    """``"T0,T1"`` (s) as (T0, T1); ValueError unless two finite numbers with T1 > T0."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 2 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"window {text!r}: expected T0,T1, two numbers of seconds, e.g. 100,120")
    return check_order(values[0], values[1])


def check_order(t0: float, t1: float) -> Tuple[float, float]:
    """(t0, t1), or ValueError when t1 is not after t0."""
    if not t1 > t0:
        raise ValueError(f"window {t0:g},{t1:g}: T1 must be after T0")
    return float(t0), float(t1)


def check_window(window: Sequence[float], data: MissionData) -> Tuple[float, float]:
    """``window`` (T0, T1 s) when it lies within the run's frames and holds two of them; ValueError otherwise."""
    t0, t1 = check_order(*window)
    t = data.debug_t
    if t0 < t[0] or t1 > t[-1]:
        raise ValueError(f"window {t0:g},{t1:g} s is outside the run: its frames span {t[0]:.1f} s to {t[-1]:.1f} s")
    if np.count_nonzero((t >= t0) & (t <= t1)) < 2:
        raise ValueError(f"window {t0:g},{t1:g} s holds fewer than two frames")
    return t0, t1


def window_data(data: MissionData, t0: float, t1: float) -> MissionData:
    """The mission's debug frames and statuses from t0 to t1 (s, both included)."""
    return replace(data, debug=[d for d in data.debug if t0 <= float(d["t"]) <= t1],
                   status=[s for s in data.status if s.get("t") is not None and t0 <= float(s["t"]) <= t1])


# --- entry points ---------------------------------------------------------------------------------------------


def make_plots(bag: Any, out_dir: Optional[Any] = None, matching: str = "time",
               summary_path: Optional[Any] = None, window: Optional[Sequence[float]] = None) -> List[Path]:
    """Write every figure for ``bag`` into ``out_dir`` (default: the bag's folder / plots) plus index.json, and the
    snapshots' camera images when the bag holds them (``FRAMES_DIR``).

    :param window: (T0, T1) s: also figure 6.28, the y / yaw commands from T0 to T1 (within the run's frames).
    Returns the figures' PNG paths. Raises FileNotFoundError / ValueError for a missing, empty or unusable bag,
    ValueError for a window that is not within the run.
    """
    data = load_bag(bag, summary_path)
    window = check_window(window, data) if window is not None else None
    out = Path(out_dir) if out_dir is not None else Path(bag).resolve().parent / "plots"
    out.mkdir(parents=True, exist_ok=True)
    cfg = _defaults()
    series = target_series(data, matching)
    shots = snapshots(data, series)
    written = [
        plot_targets_xy(data, series, out),
        plot_workspace(data, series, out, cfg),
        plot_error(data, series, out),
        plot_x_command(data, out, cfg["camera_x_targ"], series),
        plot_y_yaw_command(data, out),
        plot_z_command(data, out, cfg["h_avg_des"]),
        plot_snapshots(data, series, out, cfg, shots),
        plot_error_ellipses(data, series, out, cfg),
    ]
    if has_noise(data):
        written += [plot_noise_hist(data, out), plot_noisy_position(data, out), plot_noise_ratio(data, out)]
    if window is not None:
        written.append(plot_y_yaw_command(data, out, window))
    optional = NOISE_FIGURES + ("6.28",)  # an older run's noise or window figure must not stay behind
    for fig in optional:
        if out / FIGURE_FILES[fig] not in written:
            (out / FIGURE_FILES[fig]).unlink(missing_ok=True)
    names = panel_names(len(shots))
    frames = save_frames(data.bag, [shot.t for shot in shots], names, out / FRAMES_DIR)
    _write_index(out, bag, data, series, written, shots, window, frames)
    return written


def _write_index(out: Path, bag: Any, data: MissionData, series: TargetSeries, written: List[Path],
                 shots: List[Snapshot], window: Optional[Tuple[float, float]], frames: List[Path]) -> None:
    """index.json: what make_plots wrote and the moments and matching it used."""
    names = {p.name for p in written}
    index = {
        "bag": str(Path(bag).resolve()),
        "matching": series.matching,
        "image_size": list(IMAGE_SIZE),
        "noise": has_noise(data),
        "targ_LOC_row_switches": [{"t": t, "target": k + 1, "from_row": a, "to_row": b}
                                  for t, k, a, b in series.switches],
        "located_t": located_time(series),
        "snapshots": [{"panel": name, "t": shot.t, "event": shot.event, "reached": [k + 1 for k in shot.reached]}
                      for name, shot in zip(panel_names(len(shots)), shots)],
        "window": list(window) if window is not None else None,
        "files": [p.name for p in written],
        "snapshot_frames": [str(p.relative_to(out)) for p in frames],
        "figures": [{"figure": fig, "file": name, "title": title} for fig, name, title in FIGURES if name in names],
    }
    (out / "index.json").write_text(json.dumps(index, indent=2) + "\n")


def _window_arg(text: str) -> Tuple[float, float]:
    try:
        return parse_window(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def main(argv: Optional[Sequence[str]] = None) -> int:
    """`make plots BAG=OUT/mission.bag [WINDOW=T0,T1]`; also tools/mission.py: ``main([bag, "--out", dir])``.
    0 ok, 1 bad bag or a window outside the run, 2 bad arguments (no bag, a window that is not T0,T1 with T1 > T0)."""
    parser = argparse.ArgumentParser(prog="python -m drone_ml_main.results.plots",
                                     description="thesis chapter-6 figures (6.1-6.6, 6.10, 6.12, 6.14-6.16, 6.28) "
                                                 "from a mission bag")
    parser.add_argument("bag", nargs="?", help="the mission bag (OUT/mission.bag)")
    parser.add_argument("--out", default=None, help="folder for the PNGs (default: the bag's folder / plots)")
    parser.add_argument("--matching", choices=("time", "end"), default="time",
                        help="targ_LOC rows -> cubes: per frame (default) or once at the last frame")
    parser.add_argument("--summary", default=None, help="summary.json (default: next to the bag) for noise_sigma")
    parser.add_argument("--window", type=_window_arg, default=None, metavar="T0,T1",
                        help="also figure 6.28: the y / yaw commands from T0 to T1 s (within the run)")
    args = parser.parse_args(list(argv) if argv is not None else None)
    if not args.bag:
        print("plots: give the mission bag, e.g. make plots BAG=runs/demo/mission.bag", file=sys.stderr)
        return 2
    try:
        files = make_plots(args.bag, args.out, args.matching, args.summary, args.window)
    except (FileNotFoundError, ValueError) as exc:
        print(f"plots: {exc}", file=sys.stderr)
        return 1
    out = files[0].parent if files else Path(args.out or ".")
    print(f"plots: {len(files)} figures in {out}: " + ", ".join(p.name for p in files))
    return 0


if __name__ == "__main__":
    sys.exit(main())
