"""The thesis chapter-6 figures (results/plots.py's docstring says what each shows), each a fixed-size PNG
drawn from a :class:`~drone_ml_main.results.mission_data.MissionData` and its analysis (results/analysis.py).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import matplotlib
import numpy as np


matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Ellipse, Patch, Rectangle  # noqa: E402

from drone_ml_main.protocol import N_TARGETS, RESULT_REACHED  # noqa: E402
from drone_ml_main.results.analysis import (Snapshot, TargetSeries, _debug_array, _frame_at,  # noqa: E402
                                            _reached_target, _uav_at, has_noise, located_time, max_errors,
                                            memory_yaw_error, noise_samples, normal_percent, panel_names,
                                            snapshots, summary_sigma, window_data)
from drone_ml_main.results.matching import position_rows  # noqa: E402
from drone_ml_main.results.mission_data import MissionData  # noqa: E402


TARGET_COLOURS: Tuple[str, ...] = ("red", "blue", "green", "magenta", "black")
"""Thesis 6.1.2: target 1 red, 2 blue, 3 green, 4 magenta, 5 black."""
FIGSIZE = (12.0, 9.0)  # in
DPI = 100
IMAGE_SIZE = (int(FIGSIZE[0] * DPI), int(FIGSIZE[1] * DPI))
"""(width, height) in pixels of every figure."""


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
