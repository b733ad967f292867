#!/usr/bin/env python3
"""rostest: rviz's scene (launch/rviz.launch without rviz). robot_description is the Iris; /scene_markers/scene holds
the terrain as a TRIANGLE_LIST on the simulated terrain and one cube per target where /gazebo/get_model_state puts
it, in map: shifted by the FCU's local origin, which the test reads off the bridge (model pose - local pose)."""
import threading
import time
import unittest
import xml.etree.ElementTree as ET

import numpy as np
import rospy
import rostest
from gazebo_msgs.msg import ModelState
from gazebo_msgs.srv import GetModelState, SetModelState
from geometry_msgs.msg import PoseStamped
from visualization_msgs.msg import Marker, MarkerArray

from uav_common.scenarios import TARGET_EDGE_M
from uav_sim_bridge.vehicle import IRIS
from uav_sim_bridge.world import WorldConfig
from uav_sim_bridge.world.terrain import make_terrain_grid


def mesh_height(points: np.ndarray, x: float, y: float) -> float:
    """Height of the triangle list (3 points per triangle) at (x, y): the triangle holding it, interpolated."""
    a, b, c = points[0::3], points[1::3], points[2::3]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    u = ((x - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (y - a[:, 1])) / det
    v = ((b[:, 0] - a[:, 0]) * (y - a[:, 1]) - (x - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
    inside = np.flatnonzero((u >= -1e-9) & (v >= -1e-9) & (u + v <= 1.0 + 1e-9))
    if not len(inside):
        raise AssertionError(f"({x}, {y}) is not on the terrain mesh")
    k = inside[0]
    return float(a[k, 2] + u[k] * (b[k, 2] - a[k, 2]) + v[k] * (c[k, 2] - a[k, 2]))


class RvizSceneTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.lock = threading.Lock()
        cls.latest = None
        cls.sub = rospy.Subscriber("/scene_markers/scene", MarkerArray, cls.on_scene, queue_size=2)
        rospy.wait_for_service("/gazebo/get_model_state", timeout=60.0)
        cls.get_model = rospy.ServiceProxy("/gazebo/get_model_state", GetModelState)
        cls.set_model = rospy.ServiceProxy("/gazebo/set_model_state", SetModelState)
        cls.grid = make_terrain_grid(WorldConfig(seed=int(rospy.get_param("~seed"))))

    @classmethod
    def on_scene(cls, msg):
        with cls.lock:
            cls.latest = msg

    def wait_scene(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                msg = self.latest
            if msg is not None and predicate(msg):
                return msg
            time.sleep(0.05)
        self.fail(f"no /scene_markers/scene with {what} within {timeout:.0f} s; last: "
                  f"{None if msg is None else [(m.ns, m.id) for m in msg.markers]}")

    def local_origin(self):
        """The FCU's local origin in the world, from the bridge: the vehicle's model position less its local
        position, read twice around the model state until the vehicle stands still."""
        for _ in range(50):
            before = rospy.wait_for_message("/mavros/local_position/pose", PoseStamped, timeout=30.0).pose.position
            world = self.get_model(model_name="iris").pose.position
            after = rospy.wait_for_message("/mavros/local_position/pose", PoseStamped, timeout=30.0).pose.position
            if max(abs(before.x - after.x), abs(before.y - after.y), abs(before.z - after.z)) < 1e-5:
                return np.array([world.x - after.x, world.y - after.y, world.z - after.z])
        self.fail("the vehicle never stood still on its spawn point")

    @staticmethod
    def markers(msg, ns):
        return {m.id: m for m in msg.markers if m.ns == ns and m.action == Marker.ADD}

    def test_1_robot_description_is_the_iris(self):
        urdf = ET.fromstring(rospy.get_param("/robot_description"))
        self.assertEqual([link.get("name") for link in urdf.findall("link")], ["base_link"])
        self.assertEqual(float(urdf.find("link/inertial/mass").get("value")), IRIS.mass)
        self.assertEqual(len(urdf.findall("link/visual")), 13)  # body, four arms, motors and rotors

    def test_2_terrain_lies_on_the_simulated_terrain_in_map(self):
        msg = self.wait_scene(lambda m: self.markers(m, "terrain"), 60.0, "a terrain marker")
        terrain = self.markers(msg, "terrain")[0]
        self.assertEqual((terrain.type, terrain.header.frame_id), (Marker.TRIANGLE_LIST, "map"))
        pts = np.array([(p.x, p.y, p.z) for p in terrain.points])
        self.assertEqual(len(pts), 3 * 2 * self.grid.cells ** 2)
        self.assertEqual(len(terrain.colors), len(pts))
        np.testing.assert_allclose(pts[:, 2], self.grid.heights_at(pts[:, 0], pts[:, 1]), atol=1e-9)
        origin = self.local_origin()
        self.assertGreater(abs(origin[2]), 0.01, "the spawn should be off the level pad around the world origin")
        p = terrain.pose.position
        np.testing.assert_allclose((p.x, p.y, p.z), -origin, atol=1e-4)
        self.assertIn("trees", {m.ns for m in msg.markers})

    def check_cube_on_model(self, cube, name, origin, terrain_pts):
        model = self.get_model(model_name=name)
        self.assertTrue(model.success, model.status_message)
        w, q = model.pose.position, model.pose.orientation
        c = cube.pose.position
        np.testing.assert_allclose(np.array([c.x, c.y, c.z]) + origin, (w.x, w.y, w.z), atol=1e-4, err_msg=name)
        o = cube.pose.orientation
        np.testing.assert_allclose((o.x, o.y, o.z, o.w), (q.x, q.y, q.z, q.w), atol=1e-6, err_msg=name)
        self.assertEqual((cube.type, cube.scale.x), (Marker.CUBE, TARGET_EDGE_M))
        # the cube rests on the terrain the markers show (on its highest point under the footprint)
        gap = (w.z - 0.5 * TARGET_EDGE_M) - mesh_height(terrain_pts, w.x, w.y)
        self.assertTrue(-1e-6 <= gap < 0.3, f"{name}: bottom {gap:.3f} m above the terrain mesh at its centre")

    def test_3_cubes_sit_where_the_simulator_has_the_targets_and_follow_a_move(self):
        msg = self.wait_scene(lambda m: len(self.markers(m, "targets")) == 5, 60.0, "five cubes")
        origin = self.local_origin()
        terrain_pts = np.array([(p.x, p.y, p.z) for p in self.markers(msg, "terrain")[0].points])
        for i, cube in sorted(self.markers(msg, "targets").items()):
            self.check_cube_on_model(cube, f"target_{i}", origin, terrain_pts)
        state = ModelState(model_name="target_2", reference_frame="world")
        state.pose.position.x, state.pose.position.y = 14.0, 9.0
        state.pose.orientation.z, state.pose.orientation.w = 0.38268343, 0.92387953  # 45 deg
        self.assertTrue(self.set_model(model_state=state).success)
        moved = self.wait_scene(lambda m: abs(self.markers(m, "targets")[2].pose.position.x + origin[0] - 14.0)
                                < 1e-3, 30.0, "target_2 moved to x = 14 m")
        self.check_cube_on_model(self.markers(moved, "targets")[2], "target_2", origin, terrain_pts)


    def test_4_nodes_that_need_no_clock_do_not_receive_it(self):
        """The simulator sets its own ROS time and the scene carries none: neither subscribes to /clock
        (uav_sim_bridge.ros_clock), while the simulator's ROS time still follows the sim time it publishes."""
        import rosgraph

        deadline = time.monotonic() + 30.0
        while True:
            _, subscribed, _ = rosgraph.Master(rospy.get_name()).getSystemState()
            clock = dict(subscribed).get("/clock", [])
            if rospy.get_name() in clock or time.monotonic() > deadline:
                break
            time.sleep(0.2)
        self.assertIn(rospy.get_name(), clock)  # an ordinary node under /use_sim_time does subscribe
        self.assertNotIn("/uav_sim_bridge", clock)
        self.assertNotIn("/scene_markers", clock)
        # the simulator's own log lines are stamped with its ROS time: the sim time it reports in them
        from rosgraph_msgs.msg import Log
        from std_srvs.srv import Empty

        logs = []
        sub = rospy.Subscriber("/rosout", Log, lambda m: logs.append(m) if m.name == "/uav_sim_bridge" else None)
        time.sleep(1.0)
        for service in ("/gazebo/pause_physics", "/gazebo/unpause_physics"):
            rospy.ServiceProxy(service, Empty)()
        deadline = time.monotonic() + 20.0
        while not any("unpaused at" in m.msg for m in logs) and time.monotonic() < deadline:
            time.sleep(0.1)
        sub.unregister()
        line = next((m for m in logs if "unpaused at" in m.msg), None)
        self.assertIsNotNone(line, [m.msg for m in logs])
        t_reported = float(line.msg.rsplit("t=", 1)[1])
        self.assertGreater(t_reported, 0.0)
        self.assertAlmostEqual(line.header.stamp.to_sec(), t_reported, delta=0.05, msg=line)

if __name__ == "__main__":
    rospy.init_node("rviz_scene_test")
    rostest.rosrun("uav_sim_bridge", "rviz_scene", RvizSceneTest)
