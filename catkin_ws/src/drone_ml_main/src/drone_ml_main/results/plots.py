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
import sys
from pathlib import Path
from typing import Any, List, Optional, Sequence, Tuple

from drone_ml_main.results.analysis import (Snapshot, TargetSeries, check_order, check_window, has_noise,
                                            located_time, max_errors, memory_yaw_error, noise_samples,
                                            normal_percent, panel_names, parse_window, snapshots, summary_sigma,
                                            target_series, window_data)
from drone_ml_main.results.camera_frames import save_frames
from drone_ml_main.results.figures import (DPI, FIGSIZE, FIGURE_FILES, FIGURES, FRAMES_DIR, IMAGE_SIZE,
                                           NOISE_FIGURES, TARGET_COLOURS, _defaults, _draw_error_ellipses,
                                           plot_error, plot_error_ellipses, plot_noise_hist, plot_noise_ratio,
                                           plot_noisy_position, plot_snapshots, plot_targets_xy, plot_workspace,
                                           plot_x_command, plot_y_yaw_command, plot_z_command)
from drone_ml_main.results.mission_data import MissionData, load_bag, mission_topics, true_targets_at

# The names other code (agri_uav/mission.py, the tests) takes from this module, which held them all before it was
# split into mission_data, analysis and figures.
__all__ = [
    "DPI", "FIGSIZE", "FIGURE_FILES", "FIGURES", "FRAMES_DIR", "IMAGE_SIZE", "NOISE_FIGURES", "TARGET_COLOURS",
    "MissionData", "Snapshot", "TargetSeries", "check_order", "check_window", "has_noise", "load_bag",
    "located_time", "main", "make_plots", "max_errors", "memory_yaw_error", "mission_topics", "noise_samples",
    "normal_percent", "panel_names", "parse_window", "plot_error", "plot_error_ellipses", "plot_noise_hist",
    "plot_noise_ratio", "plot_noisy_position", "plot_snapshots", "plot_targets_xy", "plot_workspace",
    "plot_x_command", "plot_y_yaw_command", "plot_z_command", "snapshots", "summary_sigma", "target_series",
    "true_targets_at", "window_data", "_defaults", "_draw_error_ellipses",
]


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
    """`make plots BAG=OUT/mission.bag [WINDOW=T0,T1]`; also agri_uav/mission.py: ``main([bag, "--out", dir])``.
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
