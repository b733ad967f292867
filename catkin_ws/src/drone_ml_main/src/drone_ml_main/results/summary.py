"""The mission summary (OUT/summary.json): success, targets reached, times, localization and reach errors.

Built from what the policy node saw of an episode (the statuses of RL_episode_status), the final targ_LOC of the
control node and the true cube positions. Rows are paired with cubes by :mod:`drone_ml_main.results.matching`,
empty rows included, so a cube never located shows up in the error figures instead of disappearing from them.
Reach events are matched to cubes one to one within pos_toll_RL (the reward's own tolerance), so one event never
counts for two cubes standing close together. Errors are metres in map x, y; times are sim seconds of the episode
clock (from the end of the first scan): ``mission_time_s`` is the last reach (None unless a target was reached),
``episode_time_s`` the end of the episode whatever its outcome. ``real_time_factor`` is sim time over wall time of
the same interval, reset_done to the last status. ``fallbacks`` counts every bounded wait that ran out (the control
node's pose_wait and action_wait, the simulator's lockstep gate and, pipelined, its service requests withdrawn
unanswered (gate_call), this summary's wait for the last debug message),
every frame the control node answered with a hold after an error (callback_error) and every parameter read the
parameter server did not answer (param_server): a reproducible mission has none. ``lockstep_wall`` says where the
wall time of that interval went under lockstep: per frame the gate held, the wall ms the simulator waited for the
controller's answer (the control node's share: U-Net, perception, memory, guidance, the transfers) and the wall ms
of everything else (the simulator's share: physics, rendering, publishing, plus whatever else ran meanwhile); None
without lockstep. Pipelined (``lockstep_pipeline`` true: each setpoint applied one gated frame late, see
uav_sim_bridge.lockstep) the controller's share is only what the simulator's own work did not overlap.
``cpu_ms_per_sim_s`` is the CPU time (ms per simulated second, same interval) of each process of the mission's
launch, by node name (:mod:`drone_ml_main.process_cpu`; None when the policy node was not started by roslaunch).
Both are wall-clock figures: they vary from run to run, the rest of a lockstep summary does not.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from drone_ml_main import params, process_cpu, protocol
from drone_ml_main.atomic_io import atomic_write_json
from drone_ml_main.results.matching import match_events, match_rows


SCHEMA_VERSION = 2  # 2: one-to-one reach matching, episode_time_s, fallbacks, one-interval real_time_factor


@dataclass
class EpisodeRecord:
    """One episode as the policy node saw it.

    :param reset: the reset_done status (its "t" and "true_targets"). :param reached: the "reached" statuses.
    :param last: the last status. :param done_reason: why the episode ended (a table 5.3 check, or the node's own
        "no_known_target"). :param wall_s: wall-clock duration (s) from reset_done to the last status.
    :param fallbacks: counters of the waits that ran out (see the module doc).
    :param lockstep_wall: the summary's lockstep_wall (:func:`lockstep_share`).
    :param launch_cpu: two readings of :func:`drone_ml_main.process_cpu.tree_cpu` (CPU s by process of the launch),
        at reset_done and at the last status; None when the node was not started by roslaunch.
    """

    reset: Dict[str, Any]
    reached: List[Dict[str, Any]] = field(default_factory=list)
    last: Dict[str, Any] = field(default_factory=dict)
    done_reason: Optional[str] = None
    revisits: int = 0
    rescans: int = 0
    steps: int = 0
    wall_s: float = 0.0
    fallbacks: Dict[str, int] = field(default_factory=dict)
    lockstep_wall: Optional[Dict[str, Any]] = None
    launch_cpu: Optional[Tuple[Dict[str, float], Dict[str, float]]] = None


def lockstep_share(before: Optional[Dict[str, Any]], after: Optional[Dict[str, Any]]) -> Optional[Dict[str, Any]]:
    """The summary's ``lockstep_wall`` from two readings of the simulator's ~lockstep_wall ({frames, held_s,
    wall_s}, cumulative): frames held between them, and per frame the controller's and the simulator's wall ms;
    None when a reading is missing or no frame was held."""
    if not before or not after:
        return None
    frames = int(after["frames"]) - int(before["frames"])
    if frames <= 0:
        return None
    held = float(after["held_s"]) - float(before["held_s"])
    wall = float(after["wall_s"]) - float(before["wall_s"])
    return {"frames": frames, "controller_ms_per_frame": round(1000.0 * held / frames, 2),
            "simulator_ms_per_frame": round(1000.0 * (wall - held) / frames, 2)}


def _event_xy(r: Dict[str, Any]) -> Tuple[float, float]:
    """Where a reach event happened: where the UAV truly was (with GPS noise the estimated target_xy is in the
    FCU's drifted frame, metres off), else its target_xy; NaN when neither is known."""
    where = r.get("uav_true_xy") or r.get("target_xy")
    return (float(where[0]), float(where[1])) if where else (math.nan, math.nan)


def per_target(reached: Sequence[Dict[str, Any]], truth: Sequence[Tuple[float, float]],
               targ_LOC: np.ndarray, rows: Sequence[int], radius: Optional[float] = None) -> List[Dict[str, Any]]:
    """One entry per cube: true and estimated position, when it was reached and the UAV's error there.

    :param radius: reach events count for a cube within this distance (m), one to one (default pos_toll_RL)."""
    radius = params.get_float("pos_toll_RL") if radius is None else radius
    events = match_events([_event_xy(r) for r in reached], truth, radius) if reached else [-1] * len(truth)
    entries = []
    for i, j in enumerate(rows):
        hit = reached[events[i]] if events[i] >= 0 else None
        entry = {"true_xy": [round(c, 3) for c in truth[i]],
                 "estimated_xy": [round(float(c), 3) for c in targ_LOC[j]],
                 "reached_at_s": round(hit["t_episode"], 2) if hit else None, "reach_error_m": None}
        if hit and hit.get("uav_true_xy"):
            entry["reach_error_m"] = round(math.hypot(hit["uav_true_xy"][0] - truth[i][0],
                                                      hit["uav_true_xy"][1] - truth[i][1]), 3)
        entries.append(entry)
    return entries


def episode_summary(meta: Dict[str, Any], record: EpisodeRecord, truth: Sequence[Tuple[float, float]],
                    targ_LOC: np.ndarray) -> Dict[str, Any]:
    """The summary of one episode: ``meta`` (scenario, policy, seed, noise) plus the figures.

    Success: all five targets reached (done_reason all_target_reached) without a revisit.
    """
    rows = match_rows(targ_LOC, truth, include_empty=True) if truth else []
    errors = [float(np.hypot(*(targ_LOC[j] - np.asarray(truth[i])))) for i, j in enumerate(rows)]
    targets = per_target(record.reached, truth, targ_LOC, rows)
    n_reached = sum(1 for e in targets if e["reached_at_s"] is not None)
    success = (record.done_reason == protocol.ALL_TARGET_REACHED and n_reached == len(truth) == protocol.N_TARGETS
               and record.revisits == 0)
    t_reset = record.reset["t"]
    t_end = record.last.get("t", t_reset)
    summary = {"schema_version": SCHEMA_VERSION}
    summary.update(meta)
    summary.update({
        "success": bool(success), "targets_reached": n_reached, "done_reason": record.done_reason,
        "mission_time_s": round(record.reached[-1]["t_episode"], 2) if record.reached else None,
        "episode_time_s": round(float(record.last.get("t_episode", 0.0)), 2),
        # the thesis's clock counts the whole episode, from the reset (5.2.2): the same runs, measured its way
        "mission_time_thesis_clock_s": round(record.reached[-1]["t"] - t_reset, 2) if record.reached else None,
        "localization_error_m": {"mean": round(float(np.mean(errors)), 3) if errors else None,
                                 "max": round(float(np.max(errors)), 3) if errors else None},
        "per_target": targets, "revisits": record.revisits, "rescans": record.rescans, "steps": record.steps,
        "real_time_factor": round((t_end - t_reset) / record.wall_s, 2) if record.wall_s > 0 else None,
        "wall_time_s": round(record.wall_s, 1), "fallbacks": dict(record.fallbacks),
        "lockstep_wall": record.lockstep_wall,
        "cpu_ms_per_sim_s": (process_cpu.ms_per_sim_s(*record.launch_cpu, t_end - t_reset)
                             if record.launch_cpu is not None and t_end > t_reset else None)})
    return summary


def write_summary(out: str, results: List[Dict[str, Any]]) -> Optional[Path]:
    """OUT/summary.json: one episode's summary, or {"episodes": [...], "success_rate"}; nothing when out is ""."""
    if not out:
        return None
    body: Any = results[0] if len(results) == 1 else {
        "episodes": results, "success_rate": float(np.mean([r["success"] for r in results]))}
    return atomic_write_json(Path(out) / "summary.json", body)
