"""Thesis mode: the thesis's algorithms exactly, and every improvement of this port as a named switch.

Each :class:`Switch` has this port's default (``ours``) and the thesis's behaviour (``thesis``). A mission runs
with ``ours`` unless the mission's ROS parameter ``mission/thesis_mode`` is true (``make mission THESIS_MODE=1``,
launch argument ``thesis_mode:=true``), which turns every switch to ``thesis``; the mission's dict ``mission/switches``
(launch argument ``switches:="{row_max_gaps: 0}"``) overrides single switches on top, which is how ``make ablation``
takes one improvement away at a time. Both are read as :func:`drone_ml_main.params.mission_param` reads: the node's
private name first, the old names beside the node for one release only (deprecated). The nodes report the values
they ran with in the summary (``switches``).

docs/mission.md "Thesis mode" lists the table below with the thesis section each switch departs from and why.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Mapping, Optional, Tuple


@dataclass(frozen=True)
class Switch:
    """One improvement: :param name: its parameter name. :param ours: this port's default. :param thesis: the
    thesis's behaviour. :param section: the thesis section it departs from. :param why: what it buys."""

    name: str
    ours: Any
    thesis: Any
    section: str
    why: str


SWITCHES: Tuple[Switch, ...] = (
    Switch("cube_centres", True, False, "4.1.3",
           "locate the cube centre behind the seen face instead of the centroid's surface point"),
    Switch("merge_duplicates", True, False, "4.2.1",
           "merge two targ_LOC rows closer than targ_LOC_toll (one cube split by noise)"),
    Switch("lost_after_frames", 30, 0, "5.1.3",
           "forget a row not seen after this many frames over its position (0: never; phantom rows)"),
    Switch("row_max_gaps", 5, 0, "4.2.1, 6.2.3",
           "buffer rows tolerate free or stray slices (robust to the 6.2.1 noise; 0: a full line of similar values)"),
    Switch("reached_flags", "position", "row", "5.2.2, 6.1.4",
           "reached flags follow where the target was reached, not its targ_LOC row (the 6.1.4 swap)"),
    Switch("far_yaw", "bearing", "pid_state", "5.1.2",
           "far yaw loop on the bearing (rad) instead of PID_state(y) (m): a gain that does not grow with distance"),
    Switch("drop_reached_row", True, False, "5.1.3, 6.2",
           "give up a followed row that now holds a target already reached (merged or drifted onto it) instead of "
           "reaching that cube again"),
    Switch("workspace_detections", True, False, "4.2.1, table 5.4",
           "only detections inside the workspace go to memory: no target lies outside it, and a phantom there would "
           "take over a full memory's row"),
    Switch("reach_confirm_frames", 3, 1, "5.1.2, 6.2.1",
           "a reach counts after the target was seen on this many frames (1: at once; a noise-shifted detection of "
           "the cube just reached could pass for the next one)"),
    Switch("max_rescans", 3, 0, "5.3",
           "scan again when no known target is left, instead of ending the episode"),
    Switch("episode_clock", "scan_end", "reset", "5.2.2, table 5.3",
           "the episode clock (time limit, reward 250 - 0.03 t^2) starts at the end of the scan, not at the reset"),
)
BY_NAME: Dict[str, Switch] = {s.name: s for s in SWITCHES}


def effective(thesis_mode: bool = False, overrides: Optional[Mapping[str, Any]] = None) -> Dict[str, Any]:
    """Every switch's value: ``thesis`` in thesis mode, else ``ours``, then ``overrides`` (ValueError naming the
    switches for an unknown name, or a value of another type than the switch's)."""
    values = {s.name: (s.thesis if thesis_mode else s.ours) for s in SWITCHES}
    for name, value in dict(overrides or {}).items():
        if name not in BY_NAME:
            raise ValueError(f"unknown switch {name!r} (switches: {', '.join(BY_NAME)})")
        expected = type(BY_NAME[name].ours)
        if type(value) is not expected:
            raise ValueError(f"switch {name} must be a {expected.__name__}, got {value!r}")
        values[name] = value
    return values


def parse_value(name: str, text: str) -> Any:
    """The value of switch ``name`` written as ``text`` (:func:`value_text`'s; true/false or 1/0 for a flag),
    typed as the switch's default; ValueError naming the switches or the expected type otherwise."""
    if name not in BY_NAME:
        raise ValueError(f"unknown switch {name!r} (switches: {', '.join(BY_NAME)})")
    kind = type(BY_NAME[name].ours)
    if kind is bool:
        if text.lower() not in ("true", "false", "1", "0"):
            raise ValueError(f"{name} takes true or false, got {text!r}")
        return text.lower() in ("true", "1")
    try:
        return kind(text)
    except ValueError as exc:
        raise ValueError(f"switch {name} must be a {kind.__name__}, got {text!r}") from exc


def value_text(value: Any) -> str:
    """A switch value as text (true / false for a flag), what :func:`parse_value` reads back."""
    return str(value).lower() if isinstance(value, bool) else str(value)


THESIS_MODE_PARAM = "thesis_mode"  # bool, in the mission's namespace (drone_ml_main.params.mission_param)
SWITCHES_PARAM = "switches"        # dict name -> value, in the mission's namespace


def from_ros() -> Tuple[bool, Dict[str, Any]]:
    """(thesis_mode, effective switches) from the mission's ROS parameters ``mission/thesis_mode`` and
    ``mission/switches`` (:func:`drone_ml_main.params.mission_param`: ~name first, the old names deprecated)."""
    from drone_ml_main.params import mission_param

    mode = bool(mission_param(THESIS_MODE_PARAM, False))
    return mode, effective(mode, mission_param(SWITCHES_PARAM, {}) or {})
