#!/usr/bin/env python3
"""rostest: frontal/downward camera topics, rates in sim time, depth camera_info beside each depth image, and cloud
points on a cube after tf2."""
import math
import threading

import cv2
import numpy as np
import rospy
import rostest
import tf2_ros
from gazebo_msgs.msg import ModelState
from gazebo_msgs.srv import GetModelState, SetModelState
from sensor_msgs.msg import CameraInfo, Image, PointCloud2

from uav_common import frames
from uav_common.sensor_messages import cloud_to_array, image_to_bgr
from uav_sim_bridge.cameras import DOWNWARD, FRONTAL
from uav_sim_bridge.testing import MavrosTestBase


CUBE_HALF = 0.5


class BridgeCamerasTest(MavrosTestBase):
    def setUp(self):
        super().setUp()
        subs = [("/depth_camera_frontal/rgb/image_raw", Image, "front_img"),
                ("/depth_camera_frontal/depth/points", PointCloud2, "front_cloud"),
                ("/depth_camera_downward/rgb/image_raw", Image, "down_img"),
                ("/depth_camera_downward/depth/points", PointCloud2, "down_cloud")]
        subs += [(f"/depth_camera_{cam}/{topic}", cls, f"{cam}_{key}") for cam in ("frontal", "downward")
                 for topic, cls, key in (("rgb/camera_info", CameraInfo, "rgb_info"),
                                         ("depth/image_raw", Image, "depth"),
                                         ("depth/camera_info", CameraInfo, "depth_info"))]
        self.frames = {key: [] for _, _, key in subs}
        self.lock = threading.Lock()
        self.cam_subs = [rospy.Subscriber(t, c, self.on_frame, k, queue_size=50) for t, c, k in subs]

    def tearDown(self):
        for s in self.cam_subs:
            s.unregister()
        super().tearDown()

    def on_frame(self, msg, key):
        with self.lock:
            self.frames[key].append(msg)
            del self.frames[key][:-200]

    def test_1_sizes_encodings_and_sim_time_rates(self):
        self.wait_for(lambda: all(len(v) >= 3 for v in self.frames.values()), 60.0, "frames on every camera topic")
        img = self.frames["front_img"][-1]
        self.assertEqual((img.width, img.height, img.encoding), (112, 168, "bgr8"))
        self.assertEqual(img.header.frame_id, "depth_camera_frontal_optical_frame")
        cloud = self.frames["front_cloud"][-1]
        self.assertEqual((cloud.width, cloud.height), (112, 168), "frontal cloud must be organised like the image")
        self.assertEqual([f.name for f in cloud.fields], ["x", "y", "z"])
        down = self.frames["down_img"][-1]
        self.assertEqual((down.width, down.height, down.encoding), (10, 10, "bgr8"))
        info = self.frames["frontal_rgb_info"][-1]
        fx = info.K[0]
        self.assertAlmostEqual(2.0 * math.degrees(math.atan(info.width / 2.0 / fx)), 90.0, places=3)
        # rates in simulated time: stamps 0.1 s (10 Hz) and 1/3 s (3 Hz) apart
        with self.lock:
            fs = [m.header.stamp.to_sec() for m in self.frames["front_img"][-20:]]
            ds = [m.header.stamp.to_sec() for m in self.frames["down_img"][-6:]]
        self.assertAlmostEqual(float(np.median(np.diff(fs))), 0.1, delta=0.005, msg=f"frontal stamps {fs}")
        self.assertAlmostEqual(float(np.median(np.diff(ds))), 1.0 / 3.0, delta=0.01, msg=f"downward stamps {ds}")

    def test_1a_the_compiled_renderer_draws_the_frames(self):
        """~renderer defaults to fast; the node (and its render worker) says what draws the frames."""
        self.assertEqual(rospy.get_param("/uav_sim_bridge/renderer"), "fast")
        self.assertEqual(rospy.get_param("/uav_sim_bridge/renderer_used"), "fast")

    def test_1b_depth_camera_info_matches_the_depth_image(self):
        self.wait_for(lambda: all(len(v) >= 3 for v in self.frames.values()), 60.0, "frames on every camera topic")
        for cam, size in (("frontal", (112, 168)), ("downward", (10, 10))):
            with self.lock:
                depths = {m.header.stamp.to_nsec(): m for m in self.frames[f"{cam}_depth"]}
                infos = {m.header.stamp.to_nsec(): m for m in self.frames[f"{cam}_depth_info"]}
                rgb_info = self.frames[f"{cam}_rgb_info"][-1]
            both = sorted(set(depths) & set(infos))
            self.assertTrue(both, f"{cam}: no depth/camera_info stamped like a depth image")
            depth, info = depths[both[-1]], infos[both[-1]]
            self.assertEqual((depth.width, depth.height, depth.encoding), size + ("32FC1",), cam)
            self.assertEqual((info.width, info.height), (depth.width, depth.height), cam)
            self.assertEqual(info.header.frame_id, depth.header.frame_id, cam)
            # depth is rendered through the rgb image's pinhole: the same intrinsics
            self.assertEqual((tuple(info.K), tuple(info.P), tuple(info.D)),
                             (tuple(rgb_info.K), tuple(rgb_info.P), tuple(rgb_info.D)), cam)

    def test_1c_camera_link_frames(self):
        """base_link -> <camera>_link (at the mount, x along the view) -> <camera>_optical_frame (z along it)."""
        buffer = tf2_ros.Buffer(rospy.Duration(30.0))
        tf2_ros.TransformListener(buffer)
        for spec in (FRONTAL, DOWNWARD):
            link = buffer.lookup_transform("base_link", f"{spec.name}_link", rospy.Time(0), rospy.Duration(10.0))
            t = link.transform.translation
            self.assertEqual(link.header.frame_id, "base_link")
            np.testing.assert_allclose((t.x, t.y, t.z), spec.mount_xyz, atol=1e-9)
            optical = buffer.lookup_transform(f"{spec.name}_link", f"{spec.name}_optical_frame", rospy.Time(0),
                                              rospy.Duration(10.0))
            r = optical.transform.rotation
            view_in_link = frames.rotate((r.x, r.y, r.z, r.w), (0.0, 0.0, 1.0))
            np.testing.assert_allclose(view_in_link, (1.0, 0.0, 0.0), atol=1e-9, err_msg=spec.name)

    def test_2_cloud_points_on_a_cube_after_tf2(self):
        buffer = tf2_ros.Buffer(rospy.Duration(30.0))
        tf2_ros.TransformListener(buffer)
        # hover at (0, 0, 3) heading east and put target_0 four metres ahead, where the frontal camera sees it
        self.set_position_target(0.0, 0.0, 3.0, 0.0)
        self.start_stream(20.0)
        self.sim_sleep(1.0)
        self.set_mode("OFFBOARD")
        self.arm(True)
        self.wait_hold((0.0, 0.0, 3.0), 0.05, 0.05, 90.0)
        get = rospy.ServiceProxy("/gazebo/get_model_state", GetModelState)
        set_ = rospy.ServiceProxy("/gazebo/set_model_state", SetModelState)
        cube = get(model_name="target_0", relative_entity_name="map")
        move = ModelState(model_name="target_0", reference_frame="map")
        move.pose.position.x, move.pose.position.y, move.pose.position.z = 4.0, 0.0, cube.pose.position.z
        move.pose.orientation.w = 1.0
        self.assertTrue(set_(model_state=move).success)
        centre = get(model_name="target_0", relative_entity_name="map").pose.position
        after = rospy.get_rostime() + rospy.Duration(0.5)  # a frame of the cube in its new place

        def both():
            """The stamps of the frames both topics delivered: the image of the newest cloud may be on its way."""
            with self.lock:
                return ({m.header.stamp for m in self.frames["front_img"]}
                        & {m.header.stamp for m in self.frames["front_cloud"]})

        self.wait_for(lambda: max(both(), default=rospy.Time(0)) >= after, 60.0,
                      lambda: f"a frontal frame with its image and cloud after t={after.to_sec():.1f} (newest both: "
                              f"{max(both(), default=rospy.Time(0)).to_sec():.1f})")
        stamp = max(both())
        with self.lock:
            img = next(m for m in reversed(self.frames["front_img"]) if m.header.stamp == stamp)
            cloud = next(m for m in reversed(self.frames["front_cloud"]) if m.header.stamp == stamp)
        tf = buffer.lookup_transform("map", cloud.header.frame_id, stamp, rospy.Duration(10.0))
        bgr = image_to_bgr(img).astype(int)
        red = (bgr[:, :, 2] > 120) & (bgr[:, :, 1] < 90) & (bgr[:, :, 0] < 90)
        # the other four cubes are red too: keep the biggest red blob, the near cube
        count, labels, stats, _ = cv2.connectedComponentsWithStats(red.astype(np.uint8))
        self.assertGreater(count, 1, "no red pixels in the frontal image")
        biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        red = labels == biggest
        self.assertGreater(int(red.sum()), 30, "the near cube is not visible as red pixels in the frontal image")
        pts = cloud_to_array(cloud)[red]
        pts = pts[np.isfinite(pts).all(axis=1)]
        t = tf.transform.translation
        r = tf.transform.rotation
        q, tr = (r.x, r.y, r.z, r.w), (t.x, t.y, t.z)
        world = np.array([frames.transform_point(tr, q, p) for p in pts])
        c = np.array([centre.x, centre.y, centre.z])
        # distance from each point to the cube's box (0 inside), after the tf2 transform
        outside = np.clip(np.abs(world - c) - CUBE_HALF, 0.0, None)
        dist = np.linalg.norm(outside, axis=1)
        self.assertLess(float(np.percentile(dist, 95)), 0.1,
                        f"cloud points of the red pixels are not on the cube: 95th pct {np.percentile(dist, 95):.3f} m")
        self.assertLess(float(np.median(dist)), 0.05)
        self.stop_stream()


if __name__ == "__main__":
    rospy.init_node("bridge_cameras_test")
    rostest.rosrun("uav_sim_bridge", "bridge_cameras", BridgeCamerasTest)
