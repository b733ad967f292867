"""Node ``scene_markers`` (scripts/scene_markers.py): the simulated scene for rviz, as the simulator builds it from
the seed: the terrain, the trees and the target cubes (markers by :mod:`uav_sim_bridge.rviz_markers`, meshes by
:mod:`uav_sim_bridge.world.scene_mesh`). launch/rviz.launch starts it beside robot_description.

ROS parameters (private):
    ~seed (int, 0)              world seed: pass the simulator's (terrain and trees come from it)
    ~appearance (str, default)  the simulator's appearance preset (the terrain's colours)
    ~shadows (bool, true)       the simulator's ~shadows (tree shadows baked into the terrain's colours)
    ~resolution (float, 0)      m, terrain vertex spacing; 0 = the simulator's heightfield spacing (2 m, 1800
                                triangles, every triangle on the simulated surface; so is any integer fraction of it)
    ~textured (bool, true)      colour the terrain by the mean of its texture per cell (what the cameras see), else
                                by height
    ~trees (bool, true)         draw the trees
    ~cubes (bool, true)         draw the target cubes at their /gazebo/model_states poses (false where another node
                                draws them, as drone_ml_main's mission_markers does)
    ~frame_id (str, map)        the frame of the markers. ``map`` is the FCU's local frame, which the bridge's tf
                                map -> base_link uses; ``world`` is Gazebo's, which the bridge's static
                                world -> map relates to it (with several vehicles, draw in ``world``)
    ~x, ~y (float, 0)           m, the vehicle's spawn point in the world (the launch arguments x, y): the markers
                                are shifted by the local origin below it, so that they sit right in ``map``. Leave
                                0 when ~frame_id is a world frame
Subscribed: /gazebo/model_states (gazebo_msgs/ModelStates, world frame; only with ~cubes).
Published: ~scene (visualization_msgs/MarkerArray, latched): DELETEALL, "terrain" and "trees" TRIANGLE_LISTs,
    "targets" CUBEs; again, whole, whenever a target moves (by more than 1 mm), so a late subscriber gets everything.
"""
from __future__ import annotations

import threading

import rospy
from gazebo_msgs.msg import ModelStates
from visualization_msgs.msg import MarkerArray

from uav_sim_bridge import rviz_markers as rmk
from uav_sim_bridge.ros_clock import drop_clock_subscription
from uav_sim_bridge.world import WorldConfig
from uav_sim_bridge.world.scene_mesh import scene_meshes


class SceneMarkers:
    """Builds the meshes once, publishes the whole array at start and on every target move."""

    def __init__(self) -> None:
        gp = rospy.get_param
        config = WorldConfig(seed=int(gp("~seed", 0)), appearance=str(gp("~appearance", "default")),
                             shadows=bool(gp("~shadows", True)))
        resolution = float(gp("~resolution", 0.0))
        self.frame_id = str(gp("~frame_id", "map"))
        meshes = scene_meshes(config, resolution if resolution != 0.0 else None, bool(gp("~textured", True)))
        self.origin = rmk.local_origin(meshes.grid, float(gp("~x", 0.0)), float(gp("~y", 0.0)))
        self.meshes = [rmk.mesh_marker(meshes.terrain, rmk.NS_TERRAIN, self.frame_id, self.origin)]
        if bool(gp("~trees", True)) and len(meshes.trees.triangles):
            self.meshes.append(rmk.mesh_marker(meshes.trees, rmk.NS_TREES, self.frame_id, self.origin))
        self.targets: rmk.TargetPoses = {}
        self._lock = threading.Lock()
        self.pub = rospy.Publisher("~scene", MarkerArray, queue_size=1, latch=True)
        self.publish()
        rospy.loginfo("scene_markers: seed %d, terrain %d triangles, trees %d triangles, frame %s, local origin "
                      "(%.2f, %.2f, %.2f) m", config.seed, len(meshes.terrain.triangles),
                      len(meshes.trees.triangles), self.frame_id, *self.origin)
        if bool(gp("~cubes", True)):
            rospy.Subscriber("/gazebo/model_states", ModelStates, self._on_models, queue_size=1)

    def publish(self) -> None:
        self.pub.publish(rmk.scene_array(self.meshes, self.targets, self.frame_id, self.origin))

    def _on_models(self, msg: ModelStates) -> None:
        targets = rmk.target_poses(msg.name, msg.pose)
        with self._lock:
            if not rmk.poses_moved(self.targets, targets):
                return
            self.targets = targets
            self.publish()


def main() -> None:
    """Entry point of scripts/scene_markers.py."""
    rospy.init_node("scene_markers")
    drop_clock_subscription()  # the markers carry no time: the simulator need not send this node its /clock
    SceneMarkers()
    rospy.spin()


if __name__ == "__main__":
    main()
