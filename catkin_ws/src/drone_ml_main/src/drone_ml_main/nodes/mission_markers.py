"""Node ``mission_markers`` (scripts/mission_markers.py): rviz markers of the remembered targets beside the true
cubes, and the flown path (built by :mod:`drone_ml_main.results.markers`).

Topics are relative, resolved in the node's namespace (drone_ml_main.names; the root namespace's names below), but
/gazebo/model_states, which is global.
Subscribed:
    actuate_RL_choice/debug             drone_ml_main/ControlDebug, the control node's frames: targ_LOC (5 x 2, map
                                        ENU, [0, 0] = empty row), target (the chosen row, -1 none), uav [x, y, z]
                                        (the position the control node used: FCU pose + the thesis 6.2.1 noise)
    /gazebo/model_states                gazebo_msgs/ModelStates: true cube poses target_0..4 (world)
    uav_sim_bridge/ground_truth/odom    nav_msgs/Odometry: the true UAV pose (world; the flown path)
    /tf_static                          once at the start: world -> ~map_frame, which moves the true poses into
                                        ~map_frame (control.sim_services.map_origin; none: taken as they are, a
                                        warning says so)
Published:
    mission_markers    visualization_msgs/MarkerArray, frame ~map_frame (namespaces: see results.markers)
    mission_path       nav_msgs/Path, frame ~map_frame: the true trajectory, decimated (a pose every ~min_dist m or
                       max_dt s, at most max_poses poses).
Private ROS params: ~rate (2.0 Hz, most marker arrays per second of ROS time), ~path_min_dist (0.1 m),
~path_max_dt (1.0 s), ~path_max_poses (5000), ~map_frame (map), ~tf_wait (10.0 s wall: the wait for world ->
~map_frame).
"""
from __future__ import annotations

import math
from typing import Any, Dict, Optional, Tuple

import rospy
from gazebo_msgs.msg import ModelStates
from nav_msgs.msg import Odometry, Path
from visualization_msgs.msg import MarkerArray

from drone_ml_main import protocol
from drone_ml_main.control.sim_services import map_origin_or_world
from drone_ml_main.msg import ControlDebug
from drone_ml_main.names import VehicleNames
from drone_ml_main.protocol_messages import debug_record
from drone_ml_main.results.markers import PathDecimator, build_markers, build_path, true_targets_from_model_states
from uav_common import frames


class MissionMarkers:
    """The node: keeps the latest debug / cube poses, publishes markers at ~rate and the path as it grows."""

    def __init__(self) -> None:
        self.frame_id = VehicleNames.from_params(rospy.get_param).map_frame
        # the true poses come in the world frame; the markers are drawn in ~map_frame beside targ_LOC
        self.origin = map_origin_or_world(self.frame_id, float(rospy.get_param("~tf_wait", 10.0)), "mission_markers")
        self.period = 1.0 / max(0.1, float(rospy.get_param("~rate", 2.0)))
        self.decimator = PathDecimator(float(rospy.get_param("~path_min_dist", 0.1)),
                                       float(rospy.get_param("~path_max_dt", 1.0)),
                                       int(rospy.get_param("~path_max_poses", 5000)))
        self.debug: Optional[Dict[str, Any]] = None
        self.truth: Dict[int, Tuple[float, float, float]] = {}
        self._last_markers = -math.inf
        self._last_path = -math.inf
        self.pub_markers = rospy.Publisher("mission_markers", MarkerArray, queue_size=2, latch=True)
        self.pub_path = rospy.Publisher("mission_path", Path, queue_size=2, latch=True)
        rospy.Subscriber(protocol.DEBUG_TOPIC, ControlDebug, self._on_debug, queue_size=5)
        rospy.Subscriber("/gazebo/model_states", ModelStates, self._on_models, queue_size=2)
        rospy.Subscriber(protocol.GROUND_TRUTH_TOPIC, Odometry, self._on_odom, queue_size=20)

    def _now(self) -> float:
        return rospy.get_time()

    def _on_debug(self, msg: ControlDebug) -> None:
        self.debug = debug_record(msg)
        self._maybe_publish()

    def _on_models(self, msg) -> None:
        truth = {i: frames.local_from_world(p, self.origin)
                 for i, p in true_targets_from_model_states(msg.name, msg.pose).items()}
        changed = truth != self.truth
        self.truth = truth
        self._maybe_publish(force=changed)

    def _on_odom(self, msg) -> None:
        p = frames.local_from_world((msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z),
                                    self.origin)
        t = msg.header.stamp.to_sec() or self._now()
        if self.decimator.add(t, *p):
            now = self._now()
            if now - self._last_path >= self.period or now < self._last_path:
                self._last_path = now
                self.pub_path.publish(build_path(self.decimator.points, self.frame_id))

    def _maybe_publish(self, force: bool = False) -> None:
        now = self._now()
        if not force and self._last_markers <= now < self._last_markers + self.period:
            return
        self._last_markers = now
        d = self.debug or {}
        chosen = d.get("target")
        chosen = int(chosen) if isinstance(chosen, (int, float)) else -1
        self.pub_markers.publish(build_markers(d.get("targ_LOC"), self.truth, chosen, d.get("uav"), self.frame_id))


def main() -> None:
    """Entry point of scripts/mission_markers.py."""
    rospy.init_node("mission_markers")
    MissionMarkers()
    rospy.spin()


if __name__ == "__main__":
    main()
