"""The cameras of one vehicle: their topics (<camera>/rgb/..., <camera>/depth/...), rendering in line or in the
render worker (and the fallback when it gives up), and pipelined lockstep's frames rendered before their gate.

A mixin of :class:`uav_sim_bridge.sim_node.SimNode` (see :mod:`uav_sim_bridge.ros` for why mixins); its state
(frames due, the render worker, the frames rendered ahead) is set up in :meth:`CamerasMixin._init_cameras`.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Tuple

import rospy
from sensor_msgs.msg import CameraInfo, Image, PointCloud2

from uav_common import sensor_messages as sm
from uav_sim_bridge import ros_messages as rm
from uav_sim_bridge.cameras import CameraSpec, organised_point_cloud
from uav_sim_bridge.render_worker import RenderWorkerFailed
from uav_sim_bridge.sim_core import SimConfig

RENDER_WAIT_S = 5.0  # s (wall) the render worker may take for a frame before it counts as hung (restarted)


class CamerasMixin:
    """The depth cameras' topics, under ``<ns>/`` (not mavros's namespace, as Gazebo's camera plugins)."""

    def _init_cameras(self, config: SimConfig, render_process: bool) -> None:
        """Frames due per camera; pipelined, the frame whose answer is due and the frames rendered ahead.

        :param render_process: ~render_process: render in a child process where lockstep and one vehicle allow
        """
        self._unanswered: Optional[float] = None  # pipelined: s sim of the gated frame whose answer is still due
        # pipelined: the gated frames rendered before the gate, by camera: (their messages, camera-noise frame number)
        self._prerendered: Dict[str, Tuple[List[Tuple[rospy.Publisher, object]], int]] = {}
        self._render_counts: Optional[Dict[str, int]] = None  # the render worker's, once it gave up (in_process 1)
        self._frame_due = {spec.name: 0.0 for spec in config.cameras}
        self._specs = {spec.name: spec for spec in config.cameras}
        # Without lockstep, render in a child process on the other core; lockstep renders in line, since the
        # controller's answer to a frame has to arrive at that frame's sim time. Several vehicles render in line
        # too: a worker per vehicle would need the cores the vehicles' controllers run on.
        # ~renderer: the world's (and so a render worker's, which copies the world's config) camera renderer
        used = self.sim.world.use_renderer(self.config.renderer, log_warn=self._renderer_fell_back)
        self.worker = (self.sim.start_render_worker(log_warn=lambda m: rospy.logwarn(f"uav_sim_bridge: {m}"))
                       if self.cameras_on and render_process and not self.lockstep
                       and self.vehicles == 1 else None)
        self._note_renderer(self.worker.renderer_used if self.worker is not None else used)

    def _note_renderer(self, used: str) -> None:
        """Publish what draws the frames as ~renderer_used; a fallback from ~renderer is said once."""
        rospy.set_param(self._private("renderer_used"), used)
        if used != self.config.renderer:
            rospy.logwarn(f"uav_sim_bridge: camera renderer: {used}")

    def _renderer_fell_back(self, message: str) -> None:
        """The world's fast renderer gave up mid-run (World.use_renderer): log it, update ~renderer_used."""
        rospy.logwarn(f"uav_sim_bridge: {message}")
        rospy.set_param(self._private("renderer_used"), self.sim.world.renderer_used)

    def _advertise_cameras(self) -> None:
        """Each camera's five topics (rgb image and info, depth points, image and info)."""
        P = rospy.Publisher
        self.cam_pubs = {}
        for spec in self.sim.config.cameras:
            base = f"{self.prefix}{spec.name}"
            self.cam_pubs[spec.name] = dict(
                image=P(f"{base}/rgb/image_raw", Image, queue_size=2),
                info=P(f"{base}/rgb/camera_info", CameraInfo, queue_size=2),
                points=P(f"{base}/depth/points", PointCloud2, queue_size=2),
                depth=P(f"{base}/depth/image_raw", Image, queue_size=2),
                depth_info=P(f"{base}/depth/camera_info", CameraInfo, queue_size=2),
            )

    def _optical_frame(self, spec: CameraSpec) -> str:
        return f"{self.frame_prefix}{spec.name}_optical_frame"

    def _camera_wanted(self, spec: CameraSpec) -> bool:
        return any(pub.get_num_connections() for pub in self.cam_pubs[spec.name].values())

    def _publish_camera(self, spec: CameraSpec, t: float) -> None:
        with self.lock:
            frame = self.sim.render_camera(spec)
        self._publish_frame(spec, t, frame)

    def _submit_frame(self, spec: CameraSpec, t: float) -> None:
        """Ask the render worker for the frame of sim time t from the true pose now."""
        with self.lock:
            s = self.sim.true_state()
        try:
            self.worker.submit(spec, t, s.position, s.orientation)
        except RenderWorkerFailed as exc:
            self._render_in_process(exc)

    def _collect_frames(self) -> None:
        """Publish the frames the render worker has ready."""
        # frames come back a few ms later; at most two in flight so rendering keeps pace with physics
        try:
            frames = self.worker.collect(block=self.worker.in_flight > 2, timeout=RENDER_WAIT_S)
        except RenderWorkerFailed as exc:
            self._render_in_process(exc)
            return
        for name, stamp, frame in frames:
            self._publish_frame(self._specs[name], stamp, frame)

    def _render_in_process(self, exc: RenderWorkerFailed) -> None:
        """The render worker failed past its restarts: render the frames it lost, and every later one, here."""
        rospy.logwarn(f"uav_sim_bridge: render worker: {exc}; rendering in this process from now on "
                      f"({len(exc.unrendered)} lost frames rendered here)")
        self._render_counts = dict(self.worker.counters(), in_process=1)
        self.worker = None
        with self.lock:
            self.sim.stop_render_worker()
        rospy.set_param(self._private("renderer_used"), self.sim.world.renderer_used)
        for name, stamp, position, orientation in exc.unrendered:
            with self.lock:
                frame = self.sim.render_camera(self._specs[name], position, orientation)
            self._publish_frame(self._specs[name], stamp, frame)

    def _publish_frame(self, spec: CameraSpec, t: float, frame) -> None:
        for pub, msg in self._frame_messages(spec, t, frame):
            pub.publish(msg)

    def _frame_messages(self, spec: CameraSpec, t: float, frame) -> List[Tuple[rospy.Publisher, object]]:
        """The messages of one camera frame, for the topics someone listens to: (publisher, message)."""
        pubs = self.cam_pubs[spec.name]
        optical = self._optical_frame(spec)
        out: List[Tuple[rospy.Publisher, object]] = []
        if pubs["image"].get_num_connections():
            out.append((pubs["image"], sm.bgr_image(frame.bgr, t, optical)))
        info_pubs = [pubs[key] for key in ("info", "depth_info") if pubs[key].get_num_connections()]
        if info_pubs:
            info = rm.camera_info(spec, t, optical)  # depth is rendered through the rgb image's pinhole: one message
            out.extend((pub, info) for pub in info_pubs)
        if pubs["points"].get_num_connections():
            out.append((pubs["points"], sm.organised_cloud(organised_point_cloud(frame.depth_m, spec), t, optical)))
        if pubs["depth"].get_num_connections():
            out.append((pubs["depth"], sm.depth_image(frame.depth_m, t, optical)))
        return out

    def _gated_due(self, t: float) -> List[CameraSpec]:
        """The gated cameras with a frame due at ``t`` (s sim), in the configuration's order."""
        return [spec for spec in self.sim.config.cameras
                if spec.name in self.lockstep_cameras and t + 1e-9 >= self._frame_due[spec.name]]

    def _pipeline_gate(self, t: float, due: List[CameraSpec]) -> None:
        """Pipelined lockstep at a gated instant: render its frames (and build their messages) while the controller
        still works on the last one, then take that answer (the gate), before anything of this instant goes out.
        A gate that ran service requests may have moved a model: its frames are rendered again."""
        self._render_ahead(t, due)
        if self._answer_due():
            self._render_ahead(t, due, again=True)

    def _render_ahead(self, t: float, specs: List[CameraSpec], again: bool = False) -> None:
        """Render the frames of ``specs`` at ``t`` now, to send after the gate; ``again``: draw them anew with the
        noise of the frames they replace, so a run renders the same whichever gate a read-only request reached."""
        for spec in specs:
            if not self._camera_wanted(spec):
                continue
            with self.lock:
                number = self._prerendered[spec.name][1] if again and spec.name in self._prerendered else None
                frame = self.sim.render_camera(spec, number=number)
                number = self.sim.world.frames_rendered if number is None else number
            self._prerendered[spec.name] = (self._frame_messages(spec, t, frame), number)

    def _answer_due(self) -> bool:
        """Pipelined: wait for, and apply, the answer to the last gated frame sent, if one is still due; whether
        service requests ran at that gate."""
        if self._unanswered is None:
            return False
        frame_time, self._unanswered = self._unanswered, None
        ran = self._calls.ran
        self._lockstep_gate(frame_time)
        return self._calls.ran != ran

    def _publish_gated(self, spec: CameraSpec, t: float) -> None:
        """Pipelined: send a gated frame rendered before the gate (an earlier frame of the same instant answered
        first, so one frame at a time waits for its answer)."""
        if self._answer_due():
            self._render_ahead(t, [spec], again=True)
        with self.lock:
            self._lockstep.frame_published()
        messages, _ = self._prerendered.pop(spec.name, ([], 0))
        for pub, msg in messages:
            pub.publish(msg)
        self._unanswered = t

    def _publish_frames(self, t: float) -> None:
        """The camera frames due at ``t``: gated ones at their gate, the rest in line or through the worker."""
        for spec in self.sim.config.cameras:
            if t + 1e-9 >= self._frame_due[spec.name]:
                while self._frame_due[spec.name] <= t + 1e-9:  # pipelined, an ungated camera may lag a period
                    self._frame_due[spec.name] += 1.0 / spec.rate_hz
                gated = self.lockstep and spec.name in self.lockstep_cameras
                if gated and self.pipeline:
                    self._publish_gated(spec, t)
                    continue
                if gated:
                    with self.lock:
                        self._lockstep.frame_published()  # before publishing: an answer cannot precede it
                if self._camera_wanted(spec):
                    if self.worker is not None:
                        self._submit_frame(spec, t)
                    else:
                        self._publish_camera(spec, t)
                if gated:
                    self._lockstep_gate(t)
        if self.worker is not None and self.worker.in_flight:
            self._collect_frames()
