"""Telemetry of one vehicle as mavros publishes PX4's: state, local and global position, imu, altitude, battery,
GPS extras, home, mission progress and FCU status text; and, on the primary vehicle's node, /clock,
/gazebo/model_states, ~real_time_factor and the transforms (/tf, /tf_static). Once a second of sim time it also
updates the node's reported params (~lockstep_wall, ~setpoints_dropped, ~faults).

Pose, velocity, odom, imu, altitude and tf go out at ~telemetry_rate and before every camera frame; imu/data,
local_position/odom and global_position/local carry covariances (uav_sim_bridge.ros_messages; ~gps_noise_sigma
widens the horizontal position's).

A mixin of :class:`uav_sim_bridge.sim_node.SimNode` (see :mod:`uav_sim_bridge.ros` for why mixins); its state
(what was last published, when the next is due) is set up in :meth:`TelemetryMixin._init_telemetry`.
"""
from __future__ import annotations

import math
from typing import Dict, List, Optional, Tuple

import rospy
import tf2_ros
from gazebo_msgs.msg import ModelStates
from geometry_msgs.msg import PoseStamped, TransformStamped, TwistStamped
from mavros_msgs.msg import (VFR_HUD, Altitude, CameraImageCaptured, EstimatorStatus, ExtendedState, HomePosition,
                             RCIn, State, StatusText, WaypointList, WaypointReached)
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import BatteryState, Imu, NavSatFix, NavSatStatus, TimeReference
from std_msgs.msg import Float64, UInt32

from uav_common import frames
from uav_common import sensor_messages as sm
from uav_sim_bridge import ros_messages as rm
from uav_sim_bridge.fcu import modes
from uav_sim_bridge.ros_clock import OwnClock


class TelemetryMixin:
    """The mavros telemetry topics under ``<ns>/<mavros_ns>/``, ~ground_truth/odom, and the world's topics."""

    def _init_telemetry(self, primary: Optional["TelemetryMixin"]) -> None:
        """What was last published and when the next is due; the static transforms shared by every vehicle."""
        self._last_state_key: Optional[tuple] = None
        self._last_landed: Optional[int] = None
        self._last_mission_seq: Optional[Tuple[int, int]] = None
        self._reached_cursor = 0
        self._text_cursor = 0  # PX4 STATUSTEXTs published so far (fc.texts_since)
        self._faults_reported: Dict[str, object] = {}
        self._next_clock = 0.0
        self._next_telemetry = 0.0
        self._next_slow = 0.0
        self._next_state = 0.0
        self._battery = 1.0
        self._next_vfr = 0.0
        self._home_seen: Optional[Tuple[float, float, float]] = None
        # every vehicle's static transforms: the one /tf_static broadcaster latches them all at once
        self._static_tfs: List[TransformStamped] = primary._static_tfs if primary is not None else []

    def _advertise_telemetry(self) -> None:
        """The world's publishers and broadcasters (primary; the others share its tf ones), then this vehicle's."""
        P = rospy.Publisher
        if self.is_primary:
            self.own_clock = OwnClock()
            self.pub_clock = P("/clock", Clock, queue_size=10)
            self.pub_models = P("/gazebo/model_states", ModelStates, queue_size=10)
            self.pub_rtf = P("~real_time_factor", Float64, queue_size=1, latch=True)
            self.tf = tf2_ros.TransformBroadcaster()
            self.tf_static = tf2_ros.StaticTransformBroadcaster()
        else:  # one broadcaster per process: a second latched /tf_static publisher would hide the first's
            self.tf, self.tf_static = self.primary.tf, self.primary.tf_static
        self.pub_state = P(self._n("state"), State, queue_size=10, latch=True)
        self.pub_ext = P(self._n("extended_state"), ExtendedState, queue_size=10)
        self.pub_pose = P(self._n("local_position/pose"), PoseStamped, queue_size=10)
        self.pub_vel = P(self._n("local_position/velocity_local"), TwistStamped, queue_size=10)
        self.pub_vel_body = P(self._n("local_position/velocity_body"), TwistStamped, queue_size=10)
        self.pub_odom = P(self._n("local_position/odom"), Odometry, queue_size=10)
        self.pub_global = P(self._n("global_position/global"), NavSatFix, queue_size=10)
        self.pub_rel_alt = P(self._n("global_position/rel_alt"), Float64, queue_size=10)
        self.pub_global_local = P(self._n("global_position/local"), Odometry, queue_size=10)
        self.pub_home = P(self._n("home_position/home"), HomePosition, queue_size=10, latch=True)
        self.pub_alt = P(self._n("altitude"), Altitude, queue_size=10)
        self.pub_imu = P(self._n("imu/data"), Imu, queue_size=10)
        self.pub_battery = P(self._n("battery"), BatteryState, queue_size=10)
        self.pub_waypoints = P(self._n("mission/waypoints"), WaypointList, queue_size=10, latch=True)
        self.pub_reached = P(self._n("mission/reached"), WaypointReached, queue_size=10)
        self.pub_compass = P(self._n("global_position/compass_hdg"), Float64, queue_size=10)
        self.pub_raw_fix = P(self._n("global_position/raw/fix"), NavSatFix, queue_size=10)
        self.pub_raw_vel = P(self._n("global_position/raw/gps_vel"), TwistStamped, queue_size=10)
        self.pub_raw_sats = P(self._n("global_position/raw/satellites"), UInt32, queue_size=10)
        self.pub_vfr = P(self._n("vfr_hud"), VFR_HUD, queue_size=10)
        self.pub_statustext = P(self._n("statustext/recv"), StatusText, queue_size=100)
        self.pub_time_ref = P(self._n("time_reference"), TimeReference, queue_size=10)
        self.pub_estimator = P(self._n("estimator_status"), EstimatorStatus, queue_size=10)
        self.pub_rc_in = P(self._n("rc/in"), RCIn, queue_size=10)
        self.pub_camera = P(self._n("camera/image_captured"), CameraImageCaptured, queue_size=100)
        self.pub_truth = P(self._private("ground_truth/odom"), Odometry, queue_size=50)

    def _send_static_tf(self) -> None:
        """base_link -> each camera's body frame <camera>_link (REP-103, at the mount, pitched down) -> its optical
        frame; and world -> this vehicle's map (REP-105), for one vehicle too.

        world -> map is static, as PX4's EKF origin: set where the FCU boots and kept through a reset or a teleport
        (set_model_state, reset_world), which move the local position instead; DO_SET_HOME moves home, not it."""
        transforms = []
        for spec in self.sim.config.cameras:
            link = f"{self.frame_prefix}{spec.name}_link"
            transforms.append(rm.transform(self.base_frame, link, spec.mount_xyz,
                                           frames.camera_link_quat(spec.mount_pitch_down_deg)))
            transforms.append(rm.transform(link, self._optical_frame(spec), (0.0, 0.0, 0.0),
                                           frames.OPTICAL_IN_CAMERA_LINK))
        # the FCU's local frame: axes the world's, origin on the ground below the spawn point (frames.local_origin)
        transforms.append(rm.transform(self.world_frame, self.map_frame, self.sim.origin, frames.IDENTITY_QUAT))
        self._static_tfs.extend(transforms)
        self.tf_static.sendTransform(list(self._static_tfs))

    def _publish_clock(self, t: float) -> None:
        stamp = rospy.Time.from_sec(t)
        self.own_clock.set(stamp)
        self.pub_clock.publish(Clock(clock=stamp))

    def _publish_state(self, t: float, force: bool = False) -> None:
        fc = self.sim.fc
        base, _, status = fc.heartbeat(t)  # mavros derives guided / manual_input / system_status from it
        key = (fc.armed, fc.mode, base, status)
        if not force and key == self._last_state_key:
            return
        self._last_state_key = key
        self.pub_state.publish(State(header=sm.header(t, ""), connected=True, armed=fc.armed,
                                     guided=bool(base & modes.MAV_MODE_FLAG_GUIDED_ENABLED),
                                     manual_input=bool(base & modes.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED),
                                     mode=fc.mode, system_status=status))

    def _publish_telemetry(self, t: float) -> None:
        if self.pub_truth.get_num_connections():
            true = self.sim.true_state()
            self.pub_truth.publish(rm.odometry(t, true.position, true.orientation,
                                               frames.rotate_inverse(true.orientation, true.velocity),
                                               true.angular_velocity, frame_id=self.world_frame,
                                               child_frame_id=self.base_frame))
        est = self.sim.estimated_state()
        true_z = self.sim.true_state().position[2]
        pos, vel, q, w_body = est.position, est.velocity, est.orientation, est.angular_velocity
        home = self.sim.fc.home
        if self.pub_pose.get_num_connections():
            self.pub_pose.publish(PoseStamped(header=sm.header(t, self.map_frame), pose=rm.pose(pos, q)))
        if self.pub_vel.get_num_connections():
            twist = rm.twist(vel, frames.rotate(q, w_body))
            self.pub_vel.publish(TwistStamped(header=sm.header(t, self.map_frame), twist=twist))
        v_body = frames.rotate_inverse(q, vel)
        if self.pub_vel_body.get_num_connections():
            self.pub_vel_body.publish(TwistStamped(header=sm.header(t, self.base_frame),
                                                   twist=rm.twist(v_body, w_body)))
        sigma = self.sim.config.gps_noise_sigma
        if self.pub_odom.get_num_connections():
            self.pub_odom.publish(rm.odometry(t, pos, q, v_body, w_body, sigma, self.map_frame, self.base_frame))
        if self.pub_imu.get_num_connections():
            a = self.sim.linear_acceleration
            specific_force = frames.rotate_inverse(q, (a[0], a[1], a[2] + 9.81))
            self.pub_imu.publish(rm.imu(t, self.base_frame, q, w_body, specific_force))
        if self.pub_rel_alt.get_num_connections():
            self.pub_rel_alt.publish(Float64(data=pos[2] - home[2]))
        self._publish_gps_extras(t, pos, vel, q)
        if self.pub_global.get_num_connections():
            lat, lon, alt = self.sim.geodetic(pos)
            self.pub_global.publish(NavSatFix(header=sm.header(t, self.base_frame),
                                              status=NavSatStatus(status=NavSatStatus.STATUS_FIX,
                                                                  service=NavSatStatus.SERVICE_GPS),
                                              latitude=lat, longitude=lon, altitude=alt,
                                              position_covariance_type=NavSatFix.COVARIANCE_TYPE_UNKNOWN))
        if self.pub_global_local.get_num_connections():
            above_home = (pos[0] - home[0], pos[1] - home[1], pos[2] - home[2])
            self.pub_global_local.publish(rm.odometry(t, above_home, q, vel, frames.rotate(q, w_body), sigma,
                                                      self.map_frame, self.base_frame))
        if self.pub_alt.get_num_connections():
            terrain = self.sim.terrain_height_local(pos[0], pos[1])
            true_z -= self.sim.origin[2]
            amsl = self.sim.origin_geodetic[2] + pos[2]
            self.pub_alt.publish(Altitude(header=sm.header(t, self.map_frame), monotonic=pos[2], amsl=amsl,
                                          local=pos[2], relative=pos[2] - home[2],
                                          terrain=self.sim.origin_geodetic[2] + terrain,
                                          bottom_clearance=true_z - terrain))
        if self.tf.pub_tf.get_num_connections():
            self.tf.sendTransform(rm.transform(self.map_frame, self.base_frame, pos, q, t))
        landed = int(self.sim.fc.landed_state)
        if landed != self._last_landed or t >= self._next_state:
            # on every change, and at 5 Hz otherwise (as mavros republishes EXTENDED_SYS_STATE)
            self._last_landed = landed
            self._next_state = t + 0.2
            self.pub_ext.publish(ExtendedState(header=sm.header(t, ""), vtol_state=ExtendedState.VTOL_STATE_MC,
                                               landed_state=landed))

    def _publish_home(self, t: float, force: bool = False) -> None:
        """home_position/home (latched) once home is set, on every change and at 1 Hz."""
        home = self.sim.fc.home
        if home is None or (not force and home == self._home_seen):
            return
        self._home_seen = home
        lat, lon, alt = self.sim.geodetic(home)
        hp = HomePosition(header=sm.header(t, self.map_frame), position=rm.point(home),
                          orientation=rm.quaternion(frames.IDENTITY_QUAT))
        hp.geo.latitude, hp.geo.longitude, hp.geo.altitude = lat, lon, alt
        self.pub_home.publish(hp)

    def _publish_gps_extras(self, t: float, pos, vel, q) -> None:
        """compass_hdg, raw GPS fix and velocity, vfr_hud (10 Hz), as mavros derives them from PX4's streams."""
        heading = math.degrees(frames.yaw_enu_to_ned(frames.yaw_of(q))) % 360.0
        if self.pub_compass.get_num_connections():
            self.pub_compass.publish(Float64(data=heading))
        if self.pub_raw_fix.get_num_connections():
            lat, lon, alt = self.sim.geodetic(pos)
            h_acc = max(0.3, 2.0 * self.sim.config.gps_noise_sigma)
            fix = NavSatFix(header=sm.header(t, self.base_frame), latitude=lat, longitude=lon, altitude=alt,
                            status=NavSatStatus(status=NavSatStatus.STATUS_FIX, service=NavSatStatus.SERVICE_GPS),
                            position_covariance_type=NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN)
            fix.position_covariance = [h_acc ** 2, 0.0, 0.0, 0.0, h_acc ** 2, 0.0, 0.0, 0.0, 0.25]
            self.pub_raw_fix.publish(fix)
        if self.pub_raw_vel.get_num_connections():
            self.pub_raw_vel.publish(TwistStamped(header=sm.header(t, self.base_frame),
                                                  twist=rm.twist(vel, (0.0, 0.0, 0.0))))
        if t + 1e-9 >= self._next_vfr:
            self._next_vfr = t + 0.1
            if self.pub_vfr.get_num_connections():
                ground_speed = math.hypot(vel[0], vel[1])
                thrust = self.sim.fc.thrust_setpoint / self.sim.vehicle.max_total_thrust
                self.pub_vfr.publish(VFR_HUD(header=sm.header(t, self.base_frame), airspeed=ground_speed,
                                             groundspeed=ground_speed, heading=int(round(heading)) % 360,
                                             throttle=min(max(thrust, 0.0), 1.0),
                                             altitude=self.sim.origin_geodetic[2] + pos[2], climb=vel[2]))

    def _publish_slow(self, t: float) -> None:
        """1 Hz (sim) topics: state heartbeat, home, battery, estimator status, time reference, empty rc/in."""
        self._publish_state(t, force=True)
        self._publish_home(t, force=True)
        self.pub_estimator.publish(EstimatorStatus(
            header=sm.header(t, self.map_frame), attitude_status_flag=True, velocity_horiz_status_flag=True,
            velocity_vert_status_flag=True, pos_horiz_rel_status_flag=True, pos_horiz_abs_status_flag=True,
            pos_vert_abs_status_flag=True, pos_vert_agl_status_flag=True, const_pos_mode_status_flag=False,
            pred_pos_horiz_rel_status_flag=True, pred_pos_horiz_abs_status_flag=True, gps_glitch_status_flag=False,
            accel_error_status_flag=False))
        self.pub_time_ref.publish(TimeReference(header=sm.header(t, ""), time_ref=rospy.Time.from_sec(t),
                                                source="fcu"))
        self.pub_rc_in.publish(RCIn(header=sm.header(t, ""), rssi=0, channels=[]))  # no RC, as PX4 SITL
        self.pub_raw_sats.publish(UInt32(data=12))
        if self.sim.fc.armed:
            self._battery = max(0.0, self._battery - 1.0 / 1800.0)  # ~30 min endurance at hover
        self.pub_battery.publish(BatteryState(header=sm.header(t, self.base_frame),
                                              voltage=10.5 + 2.1 * self._battery,
                                              percentage=self._battery, present=True,
                                              power_supply_technology=BatteryState.POWER_SUPPLY_TECHNOLOGY_LIPO))

    def _publish_models(self, t: float) -> None:
        if not self.pub_models.get_num_connections():
            return
        names = self.sim.model_names()
        msg = ModelStates(name=names)
        for n in names:
            m = self.sim.get_model(n)
            msg.pose.append(rm.pose(m.position, m.orientation))
            msg.twist.append(rm.twist(m.linear, m.angular))
        self.pub_models.publish(msg)

    def _drain_events(self) -> None:
        """FCU events -> the log and statustext/recv (refusals and failsafes as warnings); triggered images ->
        camera/image_captured."""
        events = self.sim.fc.events
        header = sm.header(self.sim.time, "")
        while events:
            text = events.popleft()
            self._info.log("fcu", f"uav_sim_bridge: FCU: {text}")
            warn = any(word in text for word in ("refused", "failsafe", "rejected", "lost"))
            self.pub_statustext.publish(StatusText(header=header, text=text[:200],
                                                   severity=StatusText.WARNING if warn else StatusText.INFO))
        self._text_cursor, texts = self.sim.fc.texts_since(self._text_cursor)
        for severity, text in texts:  # PX4's own STATUSTEXTs, as mavros passes them on
            self.pub_statustext.publish(StatusText(header=header, text=text, severity=severity))
        images = self.sim.fc.camera_images
        while images:
            image = images.popleft()
            lat, lon, alt = self.sim.geodetic(image.position)
            home = self.sim.fc.home or (0.0, 0.0, 0.0)
            msg = CameraImageCaptured(header=sm.header(image.t, self.map_frame),
                                      orientation=rm.quaternion(image.orientation),
                                      relative_alt=image.position[2] - home[2], image_index=image.index,
                                      capture_result=1, file_url="")
            msg.geo.latitude, msg.geo.longitude, msg.geo.altitude = lat, lon, alt
            self.pub_camera.publish(msg)

    def _publish_fast(self, t: float) -> None:
        """At the telemetry rate and at every camera frame: pose and the rest, state, home, mission progress."""
        with self.lock:
            self._publish_telemetry(t)
            self._publish_state(t)
            self._publish_home(t)  # a tuple comparison unless home moved (arming, DO_SET_HOME)
            self._reached_cursor, reached = self.sim.fc.reached_since(self._reached_cursor)
            for seq in reached:
                self.pub_reached.publish(WaypointReached(header=sm.header(t, ""), wp_seq=seq))
            seq = (self.sim.fc.mission_seq, self.sim.fc.mission_version)
            if seq != self._last_mission_seq:
                self._last_mission_seq = seq
                self.pub_waypoints.publish(self._waypoint_list())
        while self._next_telemetry <= t + 1e-9:
            self._next_telemetry += self.telemetry_period

    def _publish_each_second(self, t: float) -> None:
        """Once a second of sim time: the slow topics, the models (primary), the node's reported params."""
        with self.lock:
            self._publish_slow(t)
            if self.is_primary:
                self._publish_models(t)
        if self.lockstep:
            self._report_lockstep_wall()
        if self._bad_setpoints != self._bad_setpoints_reported:  # a master call only when it changed
            self._bad_setpoints_reported = self._bad_setpoints
            rospy.set_param(self._private("setpoints_dropped"), self._bad_setpoints_reported)
        faults = self._fault_counts()
        if faults != self._faults_reported:
            self._faults_reported = faults
            rospy.set_param(self._private("faults"), faults)
        self._next_slow += 1.0

    def _fault_counts(self) -> Dict[str, object]:
        """~faults: what was survived so far (module docstring)."""
        faults: Dict[str, object] = {"loop": self.primary._faults.total,
                                     "log_lines_suppressed": self._info.suppressed_total + self._warn.suppressed_total}
        if self.mavlink is not None:
            faults["mavlink_handler_errors"] = self.mavlink.handler_errors
        render = self.worker.counters() if self.worker is not None else self._render_counts
        if render is not None:
            faults["render_worker"] = render
        return faults
