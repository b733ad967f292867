"""PX4 in miniature: flight modes, arming rules, failsafes, land detector and the cascaded controller.

The simulator node calls :meth:`FlightController.update` every physics step (240 Hz) with the true vehicle
state and gets four rotor speed commands back, as PX4 SITL would drive the Gazebo motors. Commands
arrive through mavros-like methods (set_mode, arm, takeoff, set_setpoint, ...) that return
``(ok, reason)`` and never raise on a bad request.

Frames and units: positions/velocities/accelerations in ``map`` (ENU, m, m/s, m/s^2); yaw is the ENU
heading (rad, 0 = east, counter-clockwise positive); orientation is the quaternion (x, y, z, w) rotating
``base_link`` (FLU) into map; body rates in base_link (rad/s); time is simulation time in seconds.
PX4 parameters keep PX4's names and units (degrees where PX4 uses degrees).

Control structure (PX4's multicopter cascade): position P -> velocity PID with acceleration feedforward
-> thrust vector with tilt and thrust limits -> attitude setpoint (reduced attitude, yaw weighted) ->
quaternion attitude P -> body-rate PID -> torques -> Mixer -> rotor speeds. The position/velocity
loop, mode logic and land detector run at ``outer_rate_hz`` (default 60 Hz, PX4's position controller
runs at the estimator rate of similar order); attitude and rate loops run on every call.
Plain floats only: this runs inside the simulator's Python physics loop.
"""
from __future__ import annotations

import math
from collections import deque
from typing import Deque, List, Mapping, Optional, Tuple

from uav_common.frames import Quat, Vec3, yaw_of
from ..vehicle import IRIS, IrisParams, Rotor4, VehicleState
from .camera_trigger import CameraImage
from .modes import FlightMode, LandedState
from .attitude_control import RateController
from .commander import SEVERITY_INFO, PX4Commander
from .flight_modes import FlightModes
from .mission_commands import MissionCommands
from .land_detector import LandDetector
from .offboard import OffboardInput
from .params import ParamSpec, ParamStore, ParamValue
from .position_control import PositionController, Targets
from .setpoints import AttitudeSetpoint, Setpoint


OFFBOARD_TAKEOFF_FRESH = 1.0  # s: an offboard setpoint triggers a takeoff while younger than this (PX4)
TASK_TAKEOFF_HEIGHT = 0.2  # m: outside OFFBOARD a target this far above the vehicle lifts it off (FlightTask)
TASK_TAKEOFF_VEL = 0.3  # m/s: ... or a climb rate above this


class FlightController(PX4Commander, FlightModes, MissionCommands):
    """PX4-like multicopter flight controller for one Iris.

    Args:
        params: PX4 parameter overrides applied at boot (name -> value); ValueError if one is refused.
        vehicle: vehicle model the controller is tuned for (mass and inertia play the role of PX4's
            hover-thrust estimate and rate-gain tuning).
        outer_rate_hz: rate of the position/velocity loop, mode logic and land detector.
        max_events: size of the event log ring buffer.
    """

    def __init__(self, params: Optional[Mapping[str, ParamValue]] = None, vehicle: IrisParams = IRIS,
                 outer_rate_hz: float = 60.0, max_events: int = 500) -> None:
        self._vp = vehicle
        self.pos = PositionController(vehicle)
        self.rate = RateController(vehicle)
        self._outer_period = 1.0 / outer_rate_hz
        self._idle_cmd: Rotor4 = (vehicle.idle_rotor_speed,) * 4  # type: ignore[assignment]
        self.params = ParamStore(params)  # PX4's parameter set (ValueError for a refused override)
        self._params = self.params.values
        self.params.add_listener(lambda name, value: self._apply_params())
        self.events: Deque[str] = deque(maxlen=max_events)
        self.camera_images: Deque[CameraImage] = deque(maxlen=max_events)  # triggered images, drained by callers
        self._reached_log: Deque[Tuple[int, int]] = deque(maxlen=max_events)  # (serial, item) per item reached
        self._reached_serial = 0
        self.mission_version = 0  # counts uploads and clears: who shows the mission knows when to refresh it
        self.amsl_origin = 0.0  # m AMSL of the map origin (the simulator sets it): PX4's texts give AMSL altitudes
        self._init_commander()
        self._init_runtime_state()
        self._apply_params()

    def _init_runtime_state(self) -> None:
        """Boot state: disarmed, AUTO.LOITER, no stream, nothing known about the ground yet."""
        self._mode = FlightMode.AUTO_LOITER  # PX4 boots in Hold when it has a position
        self._mode_init = True
        self._init_commander_runtime()
        self._armed = False
        self._arm_t = 0.0
        self._has_flown = False
        self.ld = LandDetector()  # landed state and the control phase (None until the first update)
        self._home: Optional[Vec3] = None
        self._home_user = False  # set_home() since the last disarm: arming keeps it

        # Offboard stream and resolved offboard targets.
        self._off = OffboardInput()
        self._rate_sp: Optional[Vec3] = None  # body rates the rate loop tracks directly (rate offboard)

        self._init_mode_state()
        self._tg = Targets()  # what the current mode asks of the position controller

        # Controller state.
        self.pos.restart()
        self.rate.restart()
        self._q_sp: Quat = (0.0, 0.0, 0.0, 1.0)
        self._thrust_sp = 0.0
        self._yawrate_ff = 0.0

        self._st: Optional[VehicleState] = None
        self._t_prev: Optional[float] = None
        self._t_outer_prev: Optional[float] = None
        self._next_outer = -math.inf

    def reset(self, t: float) -> None:
        """Reboot-like reset (the simulator's reset_world): disarmed, AUTO.LOITER, stream and home forgotten.

        Parameters and the uploaded mission survive, as they do on PX4 (the mission restarts at item 0).
        """
        mission = self._mis.items
        self._init_runtime_state()
        self._mis.load(mission)
        self._log(t, "flight controller reset")

    def notify_teleport(self, t: float, state: VehicleState) -> None:
        """The simulator moved the vehicle: restart the estimator-dependent state from the new pose.

        Integrators and the land detector restart, and the current mode re-captures its references
        (hold position, landing point) at the new pose. Offboard targets stay as they are.
        """
        self._st = state
        self._reset_integrators()
        self.ld.forget()
        self._mode_init = True
        self._next_outer = -math.inf
        self._log(t, "vehicle moved by the simulator ({:.2f}, {:.2f}, {:.2f})".format(*state.position))

    # ------------------------------------------------------------------ parameters

    def param_names(self) -> List[str]:
        """All parameter names, sorted (the MAVLink param_index is the position in this list)."""
        return self.params.names()

    def param_spec(self, name: str) -> ParamSpec:
        """Specification of a parameter (type, default, range); KeyError if unknown."""
        return self.params.spec(name)

    def param_is_int(self, name: str) -> bool:
        """Whether the parameter is an integer (mavros ParamValue.integer) one; KeyError if unknown."""
        return self.params.spec(name).is_int

    def has_param(self, name: str) -> bool:
        """Whether the parameter exists."""
        return self.params.has(name)

    def get_param(self, name: str) -> ParamValue:
        """Current value (int or float as the parameter's type); KeyError if unknown."""
        return self.params.get(name)

    def set_param(self, name: str, value: ParamValue) -> Tuple[bool, str]:
        """Set a parameter after PX4's type checks (INT32 / float32 range, finite) and the catalogue's range;
        returns (ok, reason), never raises on bad input. Atomic: a refused value leaves the old one in force."""
        return self.params.set(name, value)

    def _apply_params(self) -> None:
        """Cache parameter values in the units the control loops use."""
        self.pos.configure(self._params)
        self.rate.configure(self._params)

    # ------------------------------------------------------------------ read-only state

    @property
    def mode(self) -> str:
        """Current PX4 mode string, e.g. 'OFFBOARD'."""
        return self._mode.value

    @property
    def armed(self) -> bool:
        """Whether the motors are armed."""
        return self._armed

    @property
    def landed_state(self) -> LandedState:
        """PX4 landed state as mavros ExtendedState reports it."""
        if self.ld.landed is None:
            return LandedState.UNDEFINED
        if self.ld.landed:
            return LandedState.ON_GROUND
        if not self._armed:
            return LandedState.IN_AIR
        m = self._mode
        if m is FlightMode.AUTO_TAKEOFF or (m is FlightMode.AUTO_MISSION and self._mis.phase == "takeoff"):
            return LandedState.TAKEOFF
        if (m is FlightMode.AUTO_LAND or (m is FlightMode.AUTO_RTL and self._rtl_phase == "land")
                or (m is FlightMode.AUTO_MISSION and self._mis.phase == "land")):
            return LandedState.LANDING
        return LandedState.IN_AIR

    @property
    def home(self) -> Optional[Vec3]:
        """Home position (map ENU, m), set at arming or by set_home(); None before the first update."""
        return self._home

    @property
    def last_setpoint(self) -> Optional[Setpoint]:
        """Last accepted offboard setpoint (validated, unresolved)."""
        return self._off.last

    @property
    def last_setpoint_time(self) -> Optional[float]:
        """Sim time the last accepted offboard setpoint arrived, None if none yet."""
        return self._off.last_time

    @property
    def thrust_setpoint(self) -> float:
        """Collective thrust command, N (0 while disarmed or idle)."""
        return self._thrust_sp if self._armed and self.ld.phase != "idle" else 0.0

    # ------------------------------------------------------------------ commands

    def _log(self, t: float, msg: str) -> None:
        self.events.append(f"[t={t:.2f}s] {msg}")

    def _do_arm(self, t: float, force: bool) -> None:
        self._armed = True
        self._arm_t = t
        self._has_flown = not self.ld.landed  # a forced in-air arming counts as flying (COM_DISARM_LAND applies)
        self._reset_integrators()
        st = self._st
        if st is not None and self.ld.landed and not self._home_user:
            self._home = st.position
            self._log(t, "home set to ({:.2f}, {:.2f}, {:.2f})".format(*st.position))
        # In-air (forced) arming flies straight away; on the ground the motors idle until a climb request.
        self.ld.phase = "idle" if self.ld.landed else "fly"
        self.ld.tko_t0 = -math.inf
        self._mode_init = True
        self._next_outer = -math.inf
        self._log(t, "armed" + (" (forced)" if force else ""))

    def _do_disarm(self, t: float, why: str, px4_reason: str = "") -> None:
        """Disarm; ``px4_reason`` is PX4's word for it in "Disarmed by <reason>" (arm_disarm_reason_str)."""
        self._armed = False
        self._cruise_override = None
        self.ld.phase = "idle"
        self._home_user = False
        self._reset_integrators()
        self._log(t, f"disarmed ({why})")
        if px4_reason:
            self._px4_text(t, SEVERITY_INFO, f"Disarmed by {px4_reason}\t")
        self._disarmed_intent()

    def set_setpoint(self, setpoint: Setpoint, t: float) -> Tuple[bool, str]:
        """Accept an offboard setpoint received at time t (also feeds the stream-rate check)."""
        sp, reason = self._off.check(setpoint)
        if sp is None:
            if reason != self._off.last_error:  # a bad stream would flood the log otherwise
                self._log(t, f"setpoint rejected: {reason}")
                self._off.last_error = reason
            return False, reason
        self._off_link.heard(self.link_clock.now(t))
        if self._off.accept(sp, t):  # from attitude to position control: start the position loop afresh
            self._rate_sp = None
            self._reset_integrators()
        if self._st is not None:
            self._resolve_setpoint(sp, self._st)
        else:
            self._off.pending = True
        return True, "ok"

    def set_attitude_setpoint(self, setpoint: AttitudeSetpoint, t: float) -> Tuple[bool, str]:
        """Accept an offboard attitude / body-rate + thrust setpoint (PX4 attitude and rate offboard control)."""
        if not isinstance(setpoint, AttitudeSetpoint):
            return False, f"expected an AttitudeSetpoint, got {type(setpoint).__name__}"
        self._off.accept_attitude(setpoint, t)
        self._off_link.heard(self.link_clock.now(t))
        self._rate_sp = setpoint.body_rates if setpoint.orientation is None else None
        return True, "ok"

    # ------------------------------------------------------------------ the step

    def update(self, t: float, state: VehicleState, ground_height: float) -> Rotor4:
        """One physics step: returns rotor speed commands (rad/s, PX4 motor order)."""
        t_prev = self._t_prev
        if t_prev is None or t < t_prev:  # first call, or the simulation was reset
            dt = 0.0
            self._next_outer = -math.inf
            self._t_outer_prev = None
        else:
            dt = t - t_prev
        self._t_prev = t
        self._st = state
        if t + 1e-9 >= self._next_outer:
            t_o = self._t_outer_prev
            dto = self._outer_period if t_o is None else min(max(t - t_o, 0.0), 0.1)
            self._t_outer_prev = t
            nxt = self._next_outer + self._outer_period
            self._next_outer = nxt if nxt > t else t + self._outer_period
            self._outer(t, dto, state, ground_height)
        if not self._armed:
            return (0.0, 0.0, 0.0, 0.0)
        if self.ld.phase == "idle":
            return self._idle_cmd
        return self.rate.run(dt, state, self._q_sp, self._thrust_sp, self._yawrate_ff, self._rate_sp,
                             self._tg.lim_yawrate)

    def _reset_integrators(self) -> None:
        self.pos.reset()
        self.rate.reset()

    # ------------------------------------------------------------------ outer loop

    def _outer(self, t: float, dt: float, st: VehicleState, ground_height: float) -> None:
        """Mode logic, failsafes, land detector and position/velocity control."""
        pz, vz = st.position[2], st.velocity[2]
        yaw = yaw_of(st.orientation)
        hag = pz - ground_height - self._vp.rest_height  # height of the gear above the ground
        if self._off.pending and self._off.last is not None:
            self._resolve_setpoint(self._off.last, st)
        if self.ld.landed is None:  # first update, or after a teleport
            self.ld.initialise(t, hag, vz, self._armed)
        if self._home is None and self.ld.landed:
            self._home = st.position

        self._failsafes(t)
        if self._mode_init:
            self._mode_init = False
            self._init_mode(t, st, yaw)
        self._mode_targets(t, dt, st, yaw)
        for image in self.camera.update(t, st.position, st.orientation):
            self.camera_images.append(image)

        still = LandDetector.is_still(st)
        if not self._armed:
            self.ld.disarmed_step(t, dt, hag, still, self)
        else:
            self.ld.armed_step(t, dt, st, hag, self._climb_requested(t, pz), still, self.pos.vsp_z, self._thrust_sp,
                               yaw, self)
            self._auto_disarm(t)
        self._control_outputs(t, dt, st, yaw)

    def _control_outputs(self, t: float, dt: float, st: VehicleState, yaw: float) -> None:
        """Attitude and thrust setpoints for the rate loop, by control phase."""
        if self._armed and self.ld.phase == "fly" and self._attitude_offboard():
            self._attitude_control(st, yaw)
        elif self._armed and self.ld.phase == "fly":
            self._rate_sp = None
            self._q_sp, self._thrust_sp, self._yawrate_ff = self.pos.run(t, dt, st, yaw, self._tg, self.ld.landed,
                                                                         self.ld.tko_t0)
        elif self._armed and self.ld.phase == "contact":
            # Touchdown: level, ramp the thrust to idle, forget the integrators (PX4 limits thrust on landing).
            self._thrust_sp = self.ld.contact_thrust(t)
            self._q_sp = (0.0, 0.0, math.sin(0.5 * self.pos.yaw_sp), math.cos(0.5 * self.pos.yaw_sp))
            self._yawrate_ff = 0.0
            self.pos.clear_integrators()
        else:
            self._thrust_sp = 0.0
            self._q_sp = (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))
            self.pos.yaw_sp = yaw
            self.rate.hold(st)

    def _climb_requested(self, t: float, pz: float) -> bool:
        """The mode asks a landed vehicle to lift off (PX4's takeoff trigger); attitude offboard: thrust.

        OFFBOARD (mc_pos_control MulticopterPositionControl.cpp): a height setpoint above the vehicle, any climb
        rate or any upward acceleration, from a setpoint younger than 1 s. The other modes (the flight tasks'
        _checkTakeoff): a target 0.2 m above the vehicle, or a climb rate above 0.3 m/s.
        """
        if self._attitude_offboard():  # attitude/rate offboard: more thrust than the weight lifts off
            self.pos.vsp_z = -1.0 if self._att_thrust_n() < 0.9 * self._vp.hover_thrust else 0.0
            return self._att_thrust_n() > self._vp.hover_thrust
        tpz, tvz, taz = self._tg.tp[2], self._tg.tv[2], self._tg.ta[2]
        if self._mode is FlightMode.OFFBOARD:
            last = self._off.last_time
            return (last is not None and t < last + OFFBOARD_TAKEOFF_FRESH
                    and ((tpz is not None and tpz > pz) or (tvz is not None and tvz > 0.0)
                         or (taz is not None and taz > 0.0)))
        return ((tpz is not None and tpz > pz + TASK_TAKEOFF_HEIGHT)
                or (tvz is not None and tvz > TASK_TAKEOFF_VEL))

    def spool_up(self, t: float, yaw: float) -> None:
        """LandDetectorHost: a landed, armed vehicle was asked to climb."""
        self._reset_integrators()
        self.pos.yaw_sp = yaw
        self._log(t, "takeoff: spooling up")

    def _auto_disarm(self, t: float) -> None:
        """PX4 commander: disarm COM_DISARM_LAND after landing, COM_DISARM_PRFLT after arming without a takeoff."""
        if not (self.ld.landed and self.ld.phase == "idle"):
            return
        p = self._params
        if self._has_flown:
            lim = float(p["COM_DISARM_LAND"])
            if lim > 0.0 and t - self.ld.landed_since >= lim:
                self._do_disarm(t, f"auto: landed for {lim:g} s (COM_DISARM_LAND)", "landing")
        else:
            lim = float(p["COM_DISARM_PRFLT"])
            if lim > 0.0 and t - self._arm_t >= lim:
                self._do_disarm(t, f"auto: no takeoff within {lim:g} s of arming (COM_DISARM_PRFLT)",
                                "auto preflight disarming")

    def set_landed(self, landed: bool, t: float) -> None:
        """LandDetectorHost: the land detector changed its mind; PX4's consequences (home, mission, has flown)."""
        self.ld.landed = landed
        self.ld.still_timer = 0.0
        self.ld.contact_timer = 0.0
        if landed:
            self.ld.landed_since = t
            self._log(t, "landed")
            if self._home is None and self._st is not None:
                self._home = self._st.position  # PX4 sets home once it has a position on the ground
            if self._mode is FlightMode.AUTO_MISSION:
                self._mis.on_landed(t, self)
        else:
            if self._armed:
                self._has_flown = True
            self._log(t, "in air")

    def _resolve_setpoint(self, sp: Setpoint, st: VehicleState) -> None:
        if self._off.resolve(sp, st):
            self.pos.yaw_sp = yaw_of(st.orientation)
