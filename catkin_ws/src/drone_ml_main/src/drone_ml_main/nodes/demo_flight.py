"""The demo flight (scripts/demo_flight.py): takeoff, hover, land, through Commander only, and a summary.

ROS params (private): ~hover_altitude (m, 2.5: the thesis start_point height), ~hover_time (s sim, 5.0),
~out (str, ""): folder for summary.json (nothing written when empty).
Uses: the Commander's mavros topics and services (see drone_ml_main.control.commander).
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any, Callable, Dict, List

import rospy
from mavros_msgs.msg import ExtendedState

from drone_ml_main.atomic_io import atomic_write_json
from drone_ml_main.control.commander import Commander


LANDED_STATE_ON_GROUND = 1


def _wait(predicate: Callable[[], bool], wall_timeout: float) -> bool:
    deadline = time.monotonic() + wall_timeout
    while time.monotonic() < deadline and not rospy.is_shutdown():
        if predicate():
            return True
        time.sleep(0.05)
    return False


def fly(commander: Commander, altitude: float, hover_time: float) -> Dict[str, Any]:
    """Run the flight and return what happened (each step with sim time, success and the state seen)."""
    steps: List[Dict[str, Any]] = []
    landed_state = {"value": 0}
    sub = rospy.Subscriber(commander.topic("extended_state"), ExtendedState,
                           lambda m: landed_state.update(value=m.landed_state))
    ds = commander.drone_state

    def record(step: str, ok: bool) -> bool:
        p = commander.drone_state.position
        steps.append({"step": step, "ok": bool(ok), "t_sim": round(rospy.get_time(), 2),
                      "mode": commander.state.mode, "armed": commander.state.armed,
                      "position": [round(p.x, 3), round(p.y, 3), round(p.z, 3)]})
        rospy.loginfo("demo: %-28s %s  t=%.2f mode=%s armed=%s pos=(%.2f, %.2f, %.2f)", step,
                      "ok" if ok else "FAILED", rospy.get_time(), commander.state.mode, commander.state.armed,
                      p.x, p.y, p.z)
        return ok

    def at(target) -> bool:
        p, v = commander.drone_state.position, commander.drone_state.linear_vel
        return (max(abs(p.x - target[0]), abs(p.y - target[1]), abs(p.z - target[2])) <= 0.07
                and math.sqrt(v.x ** 2 + v.y ** 2 + v.z ** 2) <= 0.04)

    ok = record("connected to the FCU", commander.wait_for_state(60.0))
    target = (0.0, 0.0, altitude)
    ok = ok and record(f"takeoff to {altitude} m (OFFBOARD)", commander.setControlPosMode(*target))
    ok = ok and record("reached and holding (0.07 m box)", _wait(lambda: at(target), 120.0))
    if ok:
        t0 = rospy.get_time()
        _wait(lambda: rospy.get_time() - t0 >= hover_time, 120.0)
        ok = record(f"hovered {hover_time:.0f} s", at(target) or _wait(lambda: at(target), 10.0))
    max_err = 0.0
    p = ds.position
    max_err = max(abs(p.x - target[0]), abs(p.y - target[1]), abs(p.z - target[2]))
    landed = record("AUTO.LAND", commander.setAutoLandMode())
    commander.stopSetpointStream()
    landed = landed and record("touchdown (ON_GROUND)", _wait(
        lambda: landed_state["value"] == LANDED_STATE_ON_GROUND, 120.0))
    landed = landed and record("auto-disarmed", _wait(lambda: not commander.state.armed, 60.0))
    sub.unregister()
    return {"success": bool(ok and landed), "hover_altitude_m": altitude, "hover_time_s": hover_time,
            "hover_error_m": round(max_err, 4), "steps": steps}


def main() -> None:
    """Entry point of scripts/demo_flight.py."""
    rospy.init_node("demo_flight")
    commander = Commander()
    commander.updateStateAct()
    summary = fly(commander, float(rospy.get_param("~hover_altitude", 2.5)), float(rospy.get_param("~hover_time", 5.0)))
    out = str(rospy.get_param("~out", ""))
    if out:
        atomic_write_json(Path(out) / "summary.json", summary)
    raise SystemExit(0 if summary["success"] else 1)
