"""The simulator core: PyBullet world, Iris rigid body, rotor model, PX4-like flight controller and cameras.

No ROS in here: the ROS node (``sim_node``), the data-set generator and the benchmarks drive this class, and
unit tests run it without a master. Time is simulated time in seconds from the start of the run.

Frames: the physics world is Gazebo's ``world`` (ENU; ``home_geodetic`` is the geodetic position of its origin,
the models' poses are in it). The FCU's local frame ``map`` (ENU, what mavros's local_position shows) has its
origin on the ground below the spawn point, as PX4's EKF origin is where the vehicle boots; with the default spawn
at the world origin both coincide. The body is ``base_link`` (FLU).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import pybullet as p

from uav_common import frames
from uav_common.scenarios import scenario_positions
from uav_sim_bridge.cameras import DOWNWARD, FRONTAL, CameraFrame, CameraSpec
from uav_sim_bridge.fcu import bounds
from uav_sim_bridge.fcu.controller import FlightController
from uav_sim_bridge.render_worker import RenderWorker
from uav_sim_bridge.vehicle import IrisParams, MotorModel, VehicleState, linear_drag_body, rotor_wrench
from uav_sim_bridge.world import World, WorldConfig, create_iris


GRAVITY = 9.81  # m/s^2
IRIS_MODEL_NAME = "iris"
GPS_NOISE_TAU_S = 2.0  # s, correlation time of the simulated GPS position error


@dataclass
class SimConfig:
    """Everything that defines a run; identical configs give identical runs (PyBullet is deterministic)."""

    seed: int = 0
    scenario: str = "vineyard_row"
    physics_rate_hz: float = 240.0  # Hz
    gui: bool = False
    shadows: bool = True
    appearance: str = "default"  # light / season / camera preset (world.appearance)
    cameras: Tuple[CameraSpec, ...] = (FRONTAL, DOWNWARD)
    home_geodetic: Tuple[float, float, float] = (47.397742, 8.545594, 488.0)  # deg, deg, m (PX4 SITL default)
    fc_params: Dict[str, float] = field(default_factory=dict)
    world: Optional[WorldConfig] = None
    # GPS/estimator noise (m, 1 sigma, horizontal): the FCU itself believes a noisy position, like a vehicle
    # with degraded GPS. 0 = perfect state estimate.
    gps_noise_sigma: float = 0.0
    # Spawn pose in the world, as PX4's launch arguments x, y, z, R, P, Y: m, m, m above the ground, rad.
    spawn: Tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    model_name: str = IRIS_MODEL_NAME  # the vehicle's Gazebo model name (PX4's multi-vehicle worlds: iris_0, ...)
    instance: int = 0  # the vehicle's number in a world with several (PX4 SITL's -i); seeds its GPS noise


@dataclass
class ModelPose:
    """Pose and twist of a model in map (ENU)."""

    position: Tuple[float, float, float]
    orientation: Tuple[float, float, float, float]
    linear: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    angular: Tuple[float, float, float] = (0.0, 0.0, 0.0)


class Simulator:
    """One simulated world with one Iris; call :meth:`step` at the physics rate.

    Several vehicles share one world (PX4's multi-vehicle SITL): the first Simulator owns the world and the
    PyBullet client, each further one is made with ``share_world_with`` the first and adds its own Iris, FCU and
    cameras. Each is the view of its own vehicle (``fc``, ``true_state()``, ...); the world (cubes, models, time)
    is common, and :meth:`step` advances every vehicle of the world by one physics step.
    """

    def __init__(self, config: SimConfig, share_world_with: Optional["Simulator"] = None) -> None:
        self.config = config
        self.dt = 1.0 / config.physics_rate_hz
        self.render_worker: Optional[RenderWorker] = None
        if share_world_with is None:
            self.client = p.connect(p.GUI if config.gui else p.DIRECT)
            p.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=self.client)
            p.setTimeStep(self.dt, physicsClientId=self.client)
            self._world_config = config.world or WorldConfig(seed=config.seed, shadows=config.shadows,
                                                             appearance=config.appearance)
            self.world = World(self.client, self._world_config)
            self._scenario_draws = 0
            self.world.move_targets(scenario_positions(config.scenario, config.seed))
            self.fleet: List[Simulator] = [self]
        else:
            self._join(share_world_with)
        self.vehicle = IrisParams()
        self.iris = create_iris(self.client)
        self.motors = MotorModel(self.vehicle)
        self.fc = FlightController(params=dict(config.fc_params))
        self.time = 0.0
        self.steps = 0
        self._last_velocity = (0.0, 0.0, 0.0)
        self.linear_acceleration = (0.0, 0.0, 0.0)  # map ENU, m/s^2, finite difference of the velocity
        self._rng_gps = None
        if config.gps_noise_sigma < 0.0:
            raise ValueError(f"gps_noise_sigma must be >= 0, got {config.gps_noise_sigma}")
        if config.gps_noise_sigma > 0.0:
            import numpy as np

            self._rng_gps = np.random.default_rng(config.seed + 7919 + 104729 * config.instance)
        self._gps_offset = (0.0, 0.0)
        self._ground: Optional[float] = None
        if not all(math.isfinite(v) for v in config.spawn) or len(config.spawn) != 6:
            raise ValueError(f"spawn must be 6 finite numbers (x, y, z, R, P, Y), got {config.spawn!r}")
        sx, sy = config.spawn[0], config.spawn[1]
        # The FCU's local origin: on the ground below the spawn point (PX4's EKF origin is where it boots).
        ground = self.world.terrain_height
        self.origin = frames.local_origin(sx, sy, ground(sx, sy), ground(0.0, 0.0))
        lat0, lon0, alt0 = config.home_geodetic
        self.origin_geodetic = frames.geodetic_from_enu(self.origin, lat0, lon0, alt0)
        self.fc.amsl_origin = self.origin_geodetic[2]  # the FCU's texts give altitudes AMSL, as PX4's
        self.place_at_spawn()
        self.fc.set_home(self.estimated_state().position)

    def _join(self, owner: "Simulator") -> None:
        """Live in the world of ``owner`` (same client, terrain, cubes and clock) as one more vehicle."""
        if owner.fleet[0] is not owner:
            raise ValueError("share_world_with must be the Simulator that made the world")
        if self.config.model_name in owner.model_names():
            raise ValueError(f"model name '{self.config.model_name}' is taken in this world")
        if self.dt != owner.dt or owner.steps:
            raise ValueError("a vehicle joins a world before its first step, at the world's physics rate")
        self.client, self.world, self._world_config = owner.client, owner.world, owner._world_config
        self.fleet = owner.fleet
        self.fleet.append(self)

    @property
    def scenario_draws(self) -> int:
        """Scenario draws since the start (the world's, common to its vehicles: its owner counts them)."""
        return self.fleet[0]._scenario_draws

    # --- state ----------------------------------------------------------------------------------------------

    def true_state(self) -> VehicleState:
        """The vehicle's true state from the physics engine."""
        pos, orn = p.getBasePositionAndOrientation(self.iris, physicsClientId=self.client)
        lin, ang_world = p.getBaseVelocity(self.iris, physicsClientId=self.client)
        return VehicleState(
            position=tuple(pos),
            velocity=tuple(lin),
            orientation=tuple(orn),
            angular_velocity=frames.rotate_inverse(orn, ang_world),
        )

    def estimated_state(self) -> VehicleState:
        """What the FCU believes, in its local frame: the true state less the local origin, plus the GPS noise
        offset (horizontal), if configured."""
        s = self.true_state()
        o = self.origin
        if self._rng_gps is None and o == (0.0, 0.0, 0.0):
            return s
        ox, oy = self._gps_offset
        return VehicleState(
            position=frames.local_from_world((s.position[0] + ox, s.position[1] + oy, s.position[2]), o),
            velocity=s.velocity,
            orientation=s.orientation,
            angular_velocity=s.angular_velocity,
        )

    def terrain_height(self, x: float, y: float) -> float:
        """Terrain height (m, world z) under a world point."""
        return self.world.terrain_height(x, y)

    def terrain_height_local(self, x: float, y: float) -> float:
        """Terrain height (m, local z) under a point of the FCU's local frame."""
        wx, wy, _ = frames.world_from_local((x, y, 0.0), self.origin)
        return self.world.terrain_height(wx, wy) - self.origin[2]

    def global_to_local(self, frame: int, lat: float, lon: float, alt: float) -> Tuple[float, float, float]:
        """A point in a MAVLink global frame (AMSL, above home, above terrain) -> the FCU's local ENU frame."""
        home = self.fc.home if self.fc.home is not None else (0.0, 0.0, 0.0)
        return frames.local_from_global(frame, lat, lon, alt, self.origin_geodetic, home[2], self.terrain_height_local)

    # --- stepping -------------------------------------------------------------------------------------------

    def step(self) -> None:
        """Advance the world one physics step: each vehicle's flight controller -> motors -> rotor wrench + drag,
        then PyBullet once for all of them."""
        for sim in self.fleet:
            sim._apply_wrench()
        p.stepSimulation(physicsClientId=self.client)
        for sim in self.fleet:
            sim._advance_clock()

    def _apply_wrench(self) -> None:
        """This vehicle's share of a step: its FCU's command turned into the force and torque on its body."""
        true = self.true_state()
        if self._rng_gps is not None and self.steps % int(self.config.physics_rate_hz / 10) == 0:
            # A GPS fix at 10 Hz. GPS error wanders slowly rather than jumping fix to fix: a first-order
            # Gauss-Markov process with correlation time GPS_NOISE_TAU_S and standard deviation gps_noise_sigma.
            sigma = self.config.gps_noise_sigma
            a = math.exp(-0.1 / GPS_NOISE_TAU_S)
            b = sigma * math.sqrt(1.0 - a * a)
            ox, oy = self._gps_offset
            self._gps_offset = (a * ox + b * float(self._rng_gps.normal()), a * oy + b * float(self._rng_gps.normal()))
        state = self.estimated_state()
        if self.steps % 8 == 0 or self._ground is None:
            # 30 Hz is plenty for the land detector, and the lookup costs more than the rest of the step.
            self._ground = self.world.terrain_height(true.position[0], true.position[1]) - self.origin[2]
        ground = self._ground
        command = self.fc.update(self.time, state, ground)
        omegas = self.motors.step(command, self.dt)
        force_body, torque_body = rotor_wrench(omegas, self.vehicle)
        q = true.orientation
        drag_body = linear_drag_body(frames.rotate_inverse(q, true.velocity), self.vehicle)
        f = frames.rotate(q, (force_body[0] + drag_body[0], force_body[1] + drag_body[1],
                              force_body[2] + drag_body[2]))
        tau = frames.rotate(q, torque_body)
        p.applyExternalForce(self.iris, -1, f, true.position, p.WORLD_FRAME, physicsClientId=self.client)
        p.applyExternalTorque(self.iris, -1, tau, p.WORLD_FRAME, physicsClientId=self.client)

    def _advance_clock(self) -> None:
        """After the physics step: the clock, and the acceleration the IMU reports."""
        self.time = (self.steps + 1) * self.dt  # no float drift over long runs
        self.steps += 1
        lin, _ = p.getBaseVelocity(self.iris, physicsClientId=self.client)
        lv = self._last_velocity
        self.linear_acceleration = ((lin[0] - lv[0]) / self.dt, (lin[1] - lv[1]) / self.dt,
                                    (lin[2] - lv[2]) / self.dt)
        self._last_velocity = tuple(lin)

    # --- cameras ------------------------------------------------------------------------------------------

    def render_camera(self, spec: CameraSpec, position: Optional[Sequence[float]] = None,
                      orientation: Optional[Sequence[float]] = None, number: Optional[int] = None) -> CameraFrame:
        """Render one camera frame from the vehicle's true pose, or from the base_link pose given (map).

        :param spec: the camera
        :param position: m, base_link in map (with orientation: a frame a render worker lost, re-rendered here)
        :param orientation: quaternion (x, y, z, w) of base_link in map
        :param number: the frame number of the camera noise (World.render): None for the next frame
        """
        if position is None or orientation is None:
            s = self.true_state()
            position, orientation = s.position, s.orientation
        # The world paints its own shadows; the TinyRenderer's shadow pass is slower and striped (see cameras.py).
        return self.world.render(spec, position, orientation, number)

    # --- models (the gazebo_msgs side) ----------------------------------------------------------------------

    def model_names(self) -> List[str]:
        """Names accepted by :meth:`get_model` / :meth:`set_model`: the vehicles of the world, then the others."""
        return [sim.config.model_name for sim in self.fleet] + sorted(self.world.models().keys())

    def _vehicle(self, name: str) -> Optional["Simulator"]:
        """The Simulator of the vehicle called ``name`` in this world, if one is."""
        return next((sim for sim in self.fleet if sim.config.model_name == name), None)

    def _body(self, name: str) -> int:
        vehicle = self._vehicle(name)
        if vehicle is not None:
            return vehicle.iris
        models = self.world.models()
        if name not in models:
            raise KeyError(f"unknown model '{name}'; known models: {', '.join(self.model_names())}")
        return models[name]

    def get_model(self, name: str) -> ModelPose:
        """Pose and twist of a model; KeyError for an unknown name."""
        body = self._body(name)
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
        lin, ang = p.getBaseVelocity(body, physicsClientId=self.client)
        return ModelPose(tuple(pos), tuple(orn), tuple(lin), tuple(ang))

    def set_model(self, name: str, pose: ModelPose) -> None:
        """Teleport a model (Gazebo's set_model_state); KeyError for an unknown name, ValueError for bad values."""
        vehicle = self._vehicle(name)
        if vehicle is not None and vehicle is not self:
            vehicle.set_model(name, pose)
            return
        body = self._body(name)
        if name in self.world.models():
            # cubes rest on the terrain with their painted shadow; only x, y and yaw are honoured
            if not all(math.isfinite(v) for v in pose.orientation):
                raise ValueError("orientation contains NaN or inf")
            problem = bounds.position_problem("position", (pose.position[0], pose.position[1], 0.0))
            if problem is not None:
                raise ValueError(problem)
            yaw = frames.yaw_of(frames.quat_normalize(pose.orientation))
            self.world.move_model(name, pose.position[0], pose.position[1], yaw)
            for worker in self._render_workers():  # never waits on its child, though the node holds its lock here
                worker.move_model(name, pose.position[0], pose.position[1], yaw)
            return
        problem = (bounds.teleport_problem(pose.position, pose.linear, pose.angular)
                   or bounds.vector_problem("orientation", pose.orientation, math.inf, ""))
        if problem is not None:  # a 1e307 m/s twist would turn the physics state into NaN
            raise ValueError(problem)
        orientation = frames.quat_normalize(pose.orientation)
        p.resetBasePositionAndOrientation(body, pose.position, orientation, physicsClientId=self.client)
        p.resetBaseVelocity(body, pose.linear, pose.angular, physicsClientId=self.client)
        if body == self.iris:
            self._ground = None
            self._last_velocity = tuple(pose.linear)
            self.motors.reset()
            self.fc.notify_teleport(self.time, self.estimated_state())

    def place_on_ground(self, x: float, y: float, yaw: float, height: float = 0.0, roll: float = 0.0,
                        pitch: float = 0.0) -> None:
        """Put the Iris on the terrain at world (x, y) (height m above resting on it), heading yaw (rad, ENU)."""
        z = self.world.terrain_height(x, y) + self.vehicle.rest_height + 0.01 + height
        self.set_model(self.config.model_name, ModelPose((x, y, z), frames.quat_from_euler(roll, pitch, yaw)))

    def place_at_spawn(self) -> None:
        """The spawn pose of the launch arguments x, y, z, R, P, Y."""
        x, y, z, roll, pitch, yaw = self.config.spawn
        self.place_on_ground(x, y, yaw, height=z, roll=roll, pitch=pitch)

    def new_scenario(self, scenario: Optional[str] = None) -> List[Tuple[float, float]]:
        """Move the five cubes to a fresh draw of the scenario (seed + number of earlier draws)."""
        self.fleet[0]._scenario_draws += 1
        positions = scenario_positions(scenario or self.config.scenario, self.config.seed + self.scenario_draws)
        self.world.move_targets(positions)
        for worker in self._render_workers():
            for name, (x, y) in zip(self.world.target_names, positions):
                worker.move_model(name, x, y, 0.0)
        return positions

    def _render_workers(self) -> List[RenderWorker]:
        """The render workers of this world's vehicles: each holds a copy of the world to keep in step."""
        return [sim.render_worker for sim in self.fleet if sim.render_worker is not None]

    def reset_world(self) -> List[Tuple[float, float]]:
        """Gazebo's reset_world as the thesis uses it: every UAV back at its spawn pose, cubes moved."""
        for sim in self.fleet:
            sim.fc.reset(sim.time)
            sim.place_at_spawn()
        return self.new_scenario()

    def geodetic(self, position: Sequence[float]) -> Tuple[float, float, float]:
        """(lat deg, lon deg, alt m AMSL) of a point of the FCU's local frame."""
        lat0, lon0, alt0 = self.origin_geodetic
        return frames.geodetic_from_enu(position, lat0, lon0, alt0)

    def start_render_worker(self, log_warn: Callable[[str], None] = lambda message: None) -> RenderWorker:
        """Render cameras in a child process from now on (see render_worker); returns it.

        :param log_warn: where the worker reports restarts and dropped frames
        """
        if self.render_worker is None:
            xy = [(x, y) for x, y, _ in self.world.target_positions()]
            self.render_worker = RenderWorker(self._world_config, xy, self.config.cameras, log_warn=log_warn)
        return self.render_worker

    def stop_render_worker(self) -> None:
        """Render in this process from now on (:meth:`render_camera`): stop the worker, mirror no more moves."""
        if self.render_worker is not None:
            self.render_worker.close()
            self.render_worker = None

    def close(self) -> None:
        """Stop the render worker; the world's owner also disconnects the PyBullet client (every vehicle's)."""
        self.stop_render_worker()
        if self.fleet[0] is self and self.client is not None and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = None
