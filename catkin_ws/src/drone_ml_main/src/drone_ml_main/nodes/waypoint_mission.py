"""The GPS-only baseline the thesis argues against (1.1.1, 1.1.3): `make mission POLICY=waypoint`.

No camera: the surveyed cube positions are uploaded as an AUTO.MISSION (nearest-first order from the start
point), flown at the thesis's 3.5 m, and each cube counts as reached when the FCU reports its mission item
reached. The FCU navigates on what it believes, so with GPS noise (the bridge's ~gps_noise_sigma) it sprays where
it thinks the cube is; reach_error_m (true UAV position to the cube centre) measures that, to compare with the
vision-guided `nearest` policy. Writes the same OUT/summary.json as iris_follow_targets.

ROS params (private): ~scenario, ~seed (the cubes are moved to scenario_positions(scenario, seed), the layout the
vision missions fly), ~altitude (3.5 m, h_avg_des), ~hold_time (1.0 s over each cube), ~acceptance_radius
(0.3 m), ~out, ~gps_noise_sigma (for the summary), ~timeout (s wall, 600), ~mavros_ns (mavros,
drone_ml_main.names).
Uses (relative, resolved in the node's namespace): mavros/mission/push, mavros/set_mode, mavros/cmd/arming,
mavros/mission/reached, mavros/state (under ~mavros_ns), uav_sim_bridge/ground_truth/odom (world), /tf_static once
(world -> ~map_frame: the world's poses into the mission's map frame); and Gazebo's global /gazebo/set_model_state,
/gazebo/get_model_state.
"""
from __future__ import annotations

import math
import threading
import time
from typing import Dict, List, Tuple

import rospy
from gazebo_msgs.msg import ModelState
from gazebo_msgs.srv import SetModelState
from mavros_msgs.msg import CommandCode, State, Waypoint, WaypointReached
from mavros_msgs.srv import CommandBool, SetMode, WaypointPush
from nav_msgs.msg import Odometry

from drone_ml_main import protocol
from drone_ml_main.control.sim_services import (GAZEBO_SET_MODEL_STATE, MODEL_REFERENCE_FRAME,
                                                map_origin_or_world, model_position)
from drone_ml_main.names import VehicleNames
from drone_ml_main.results.summary import write_summary
from uav_common import frames
from uav_common.scenarios import scenario_positions


def nearest_first(start: Tuple[float, float], targets: List[Tuple[float, float]]) -> List[int]:
    """Visiting order of the targets, always the nearest unvisited one next (thesis 5.3)."""
    order: List[int] = []
    here = start
    left = list(range(len(targets)))
    while left:
        i = min(left, key=lambda k: math.hypot(targets[k][0] - here[0], targets[k][1] - here[1]))
        order.append(i)
        left.remove(i)
        here = targets[i]
    return order


class WaypointMission:
    def __init__(self) -> None:
        gp = rospy.get_param
        self.scenario = str(gp("~scenario", "vineyard_row"))
        self.seed = int(gp("~seed", 0))
        self.altitude = float(gp("~altitude", 3.5))
        self.hold_time = float(gp("~hold_time", 1.0))
        self.radius = float(gp("~acceptance_radius", 0.3))
        self.out = str(gp("~out", ""))
        self.gps_noise = float(gp("~gps_noise_sigma", 0.0))
        self.timeout = float(gp("~timeout", 600.0))
        names = VehicleNames.from_params(gp)
        mavros = names.mavros
        # Gazebo's model poses and the ground truth are in the world; the mission flies in names.map_frame
        self.origin = map_origin_or_world(names.map_frame, 10.0, "waypoint_mission")
        for srv in (mavros("mission/push"), mavros("set_mode"), mavros("cmd/arming"), GAZEBO_SET_MODEL_STATE):
            rospy.wait_for_service(srv, timeout=60.0)
        self.push = rospy.ServiceProxy(mavros("mission/push"), WaypointPush)
        self.set_mode = rospy.ServiceProxy(mavros("set_mode"), SetMode)
        self.arm = rospy.ServiceProxy(mavros("cmd/arming"), CommandBool)
        self.set_model = rospy.ServiceProxy(GAZEBO_SET_MODEL_STATE, SetModelState)
        self.lock = threading.Lock()
        self.reached: Dict[int, float] = {}  # mission seq -> sim time reported reached
        self.truth: List[Tuple[float, float, float]] = []  # (t, x, y) of the true pose
        self.state = State()
        rospy.Subscriber(protocol.GROUND_TRUTH_TOPIC, Odometry, self._on_truth, queue_size=50)
        rospy.Subscriber(mavros("mission/reached"), WaypointReached, self._on_reached, queue_size=50)
        rospy.Subscriber(mavros("state"), State, lambda m: setattr(self, "state", m), queue_size=10)

    def _on_truth(self, msg: Odometry) -> None:
        with self.lock:
            p = frames.local_from_world((msg.pose.pose.position.x, msg.pose.pose.position.y, 0.0), self.origin)
            self.truth.append((msg.header.stamp.to_sec(), p[0], p[1]))

    def _on_reached(self, msg: WaypointReached) -> None:
        with self.lock:
            self.reached.setdefault(msg.wp_seq, msg.header.stamp.to_sec())

    def run(self) -> dict:
        cubes = scenario_positions(self.scenario, self.seed)
        for i, (x, y) in enumerate(cubes):
            ms = ModelState(model_name=f"target_{i}", reference_frame=MODEL_REFERENCE_FRAME)
            ms.pose.position.x, ms.pose.position.y = frames.world_from_local((x, y, 0.0), self.origin)[:2]
            ms.pose.orientation.w = 1.0
            self.set_model(model_state=ms)
        surveyed = []  # where the simulator rested them (the GPS survey of this baseline); else where they were put
        for i, xy in enumerate(cubes):
            position = model_position(f"target_{i}", 60.0, self.origin)
            surveyed.append(position[:2] if position is not None else tuple(xy))
        order = nearest_first((0.0, 0.0), surveyed)
        items = [Waypoint(frame=Waypoint.FRAME_LOCAL_ENU, command=CommandCode.NAV_TAKEOFF, z_alt=self.altitude,
                          autocontinue=True)]
        for i in order:
            items.append(Waypoint(frame=Waypoint.FRAME_LOCAL_ENU, command=CommandCode.NAV_WAYPOINT, autocontinue=True,
                                  param1=self.hold_time, param2=self.radius, x_lat=surveyed[i][0],
                                  y_long=surveyed[i][1], z_alt=self.altitude))
        items.append(Waypoint(frame=Waypoint.FRAME_LOCAL_ENU, command=CommandCode.NAV_RETURN_TO_LAUNCH,
                              autocontinue=True))
        if not self.push(start_index=0, waypoints=items).success:
            raise RuntimeError("mission upload refused")
        wall0 = time.monotonic()
        ok = self.set_mode(base_mode=0, custom_mode="AUTO.MISSION").mode_sent and self.arm(value=True).success
        t_start = rospy.get_time()
        last_seq = len(order)  # items 1..5 are the cubes
        deadline = time.monotonic() + self.timeout
        while ok and not rospy.is_shutdown() and time.monotonic() < deadline:
            with self.lock:
                if last_seq in self.reached:
                    break
            time.sleep(0.05)
        wall = time.monotonic() - wall0
        rospy.sleep(self.hold_time + 0.2)  # the last hold window
        per_target = []
        for seq, i in enumerate(order, start=1):
            hit = self.reached.get(seq)
            error = None
            if hit is not None:
                # where it hovers (would spray) while it holds over the item: mean true distance over the hold
                with self.lock:
                    window = [math.hypot(x - surveyed[i][0], y - surveyed[i][1])
                              for t, x, y in self.truth if hit <= t <= hit + self.hold_time]
                error = round(sum(window) / len(window), 3) if window else None
            entry = {"true_xy": [round(c, 3) for c in surveyed[i]], "estimated_xy": [round(c, 3) for c in surveyed[i]],
                     "reached_at_s": round(hit - t_start, 2) if hit is not None else None, "reach_error_m": error}
            per_target.append(entry)
        n = sum(1 for e in per_target if e["reached_at_s"] is not None)
        times = [e["reached_at_s"] for e in per_target if e["reached_at_s"] is not None]
        return {"scenario": self.scenario, "policy": "waypoint", "seed": self.seed, "noise_sigma": 0.0,
                "gps_noise_sigma": self.gps_noise, "success": bool(ok and n == len(order)), "targets_reached": n,
                "done_reason": "all_target_reached" if n == len(order) else "timeout",
                "mission_time_s": max(times) if times else None,
                # the surveyed positions are used as they are: no localization from the camera
                "localization_error_m": {"mean": 0.0, "max": 0.0},
                "per_target": per_target, "revisits": 0, "rescans": 0, "steps": len(order),
                "real_time_factor": round((rospy.get_time() - t_start) / wall, 2) if wall > 0 else None,
                "wall_time_s": round(wall, 1)}


def main() -> None:
    """Entry point of scripts/waypoint_mission.py."""
    rospy.init_node("waypoint_mission")
    node = WaypointMission()
    summary = node.run()
    write_summary(node.out, [summary])
    rospy.signal_shutdown("waypoint mission finished")
