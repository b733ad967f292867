"""Gazebo's services of the world (on the primary vehicle's node): set/get_model_state, pause/unpause_physics,
reset_world / reset_simulation.

Frames, as gazebo_ros's: model poses and twists are in the world frame (``world``), and the names "", "world",
"map" and "/map" all mean it (gazebo_ros treats ``map`` as the world, a FIXME of its own: it is NOT mavros's
``map``, the FCU's local frame, which the /tf_static world -> map transform places). get_model_state answers
relative to another model when ``relative_entity_name`` names one (pose in that model's frame, velocities less its
own, in its axes), else refuses as gazebo_ros does; its header's frame_id says the frame of the answer (``world``, or
the model's name), where gazebo_ros echoes the request's name.

A mixin of :class:`uav_sim_bridge.sim_node.SimNode` (see :mod:`uav_sim_bridge.ros` for why mixins). Its one
piece of state, ``paused``, is the step loop's too and is set by SimNode.__init__ from ~start_paused.
"""
from __future__ import annotations

from typing import List

import rospy
from gazebo_msgs.srv import GetModelState, GetModelStateResponse, SetModelState, SetModelStateResponse
from std_srvs.srv import Empty, EmptyResponse

from uav_common import frames
from uav_common import sensor_messages as sm
from uav_sim_bridge import ros_messages as rm
from uav_sim_bridge.sim_core import ModelPose

# the names gazebo_ros takes for its inertial (world) frame in get_model_state / set_model_state
WORLD_FRAME_NAMES = ("", "world", "map", "/map")


class GazeboServicesMixin:
    """/gazebo/*: the world's models and physics (global names, as Gazebo's)."""

    def _serve_gazebo(self) -> List[rospy.Service]:
        """Advertise the Gazebo services, each handler as ``_at_gate`` runs it."""
        V = self._service
        return [
            V("/gazebo/set_model_state", SetModelState, self._srv_set_model_state),
            V("/gazebo/get_model_state", GetModelState, self._srv_get_model_state),
            V("/gazebo/pause_physics", Empty, self._srv_pause),
            V("/gazebo/unpause_physics", Empty, self._srv_unpause),
            V("/gazebo/reset_world", Empty, self._srv_reset_world),
            V("/gazebo/reset_simulation", Empty, self._srv_reset_world),
        ]

    def _srv_set_model_state(self, req) -> SetModelStateResponse:
        s = req.model_state
        frame = s.reference_frame.strip()
        if frame not in WORLD_FRAME_NAMES:
            return SetModelStateResponse(success=False, status_message=f"reference_frame '{frame}' not supported "
                                         "(use world; map and '' mean the world too, as in gazebo_ros)")
        pose = ModelPose(
            (s.pose.position.x, s.pose.position.y, s.pose.position.z),
            (s.pose.orientation.x, s.pose.orientation.y, s.pose.orientation.z, s.pose.orientation.w),
            (s.twist.linear.x, s.twist.linear.y, s.twist.linear.z),
            (s.twist.angular.x, s.twist.angular.y, s.twist.angular.z))
        with self.lock:
            try:
                self.sim.set_model(s.model_name, pose)
            except (KeyError, ValueError) as exc:
                msg = str(exc).strip("'\"")
                self._warn.log("set_model_state refused", f"uav_sim_bridge: set_model_state refused: {msg}")
                return SetModelStateResponse(success=False, status_message=msg)
        return SetModelStateResponse(success=True, status_message=f"moved {s.model_name}")

    def _srv_get_model_state(self, req) -> GetModelStateResponse:
        relative = req.relative_entity_name.strip()
        with self.lock:
            try:
                m = self.sim.get_model(req.model_name)
            except KeyError as exc:
                return GetModelStateResponse(success=False, status_message=str(exc).strip("'\""))
            try:
                frame = None if relative in WORLD_FRAME_NAMES else self.sim.get_model(relative)
            except KeyError as exc:  # neither a name of the world frame nor a model (gazebo_ros refuses it too)
                return GetModelStateResponse(success=False, status_message="relative_entity_name: " +
                                             str(exc).strip("'\""))
            stamp = self.sim.time
        frame_id = self.world_frame
        if frame is not None:
            m, frame_id = _relative_to(frame, m), relative
        return GetModelStateResponse(header=sm.header(stamp, frame_id), pose=rm.pose(m.position, m.orientation),
                                     twist=rm.twist(m.linear, m.angular), success=True, status_message="ok")

    def _srv_pause(self, req) -> EmptyResponse:
        with self.lock:
            self.paused = True
        self._info.log("pause", f"uav_sim_bridge: physics paused at t={self.sim.time:.3f}")
        return EmptyResponse()

    def _srv_unpause(self, req) -> EmptyResponse:
        with self.lock:
            self.paused = False
            self._pacing_reset = True
        self._info.log("unpause", f"uav_sim_bridge: physics unpaused at t={self.sim.time:.3f}")
        return EmptyResponse()

    def _srv_reset_world(self, req) -> EmptyResponse:
        with self.lock:
            positions = self.sim.reset_world()
        self._info.log("reset_world", "uav_sim_bridge: world reset; targets at " +
                       ", ".join(f"({x:.1f}, {y:.1f})" for x, y in positions))
        return EmptyResponse()


def _relative_to(frame: ModelPose, model: ModelPose) -> ModelPose:
    """A model's world pose and twist -> relative to another model, as gazebo_ros's get_model_state gives them."""
    position, orientation = frames.relative_pose(frame.position, frame.orientation, model.position, model.orientation)
    return ModelPose(position, orientation, frames.relative_velocity(frame.orientation, frame.linear, model.linear),
                     frames.relative_velocity(frame.orientation, frame.angular, model.angular))
