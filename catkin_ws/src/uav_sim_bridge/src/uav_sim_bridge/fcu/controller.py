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
import numbers
from collections import deque
from typing import Deque, List, Mapping, Optional, Sequence, Tuple

from ..frames import Quat, Vec3, wrap_pi, yaw_of
from ..vehicle import GRAVITY, IRIS, IrisParams, Rotor4, VehicleState
from .camera_trigger import CameraImage, CameraTrigger
from .modes import ARMABLE_MODES, MANUAL_MODES, UNSUPPORTED_PX4_MODES, FlightMode, LandedState
from .mission import MissionCommand, MissionItem, MissionItemError, MissionRunner, checked_items, infeasible_reason
from .attitude_control import RateController
from .params import ParamSpec, ParamStore, ParamValue
from .position_control import TAKEOFF_TRIGGER_VEL, PositionController, Targets
from .setpoints import (AttitudeSetpoint, OptVec3, Setpoint, SetpointError, SetpointFrame, validate_setpoint)


_TAKEOFF_TRIGGER_HEIGHT = 0.2  # m: a landed vehicle spools up when its target is this far above it
_LIFTOFF_HEIGHT = 0.15  # m above the resting height: the land detector reports "in air"
_CONTACT_HEIGHT = 0.08  # m above the resting height counted as touching the ground
_CONTACT_VZ = 0.25  # m/s
_CONTACT_DEBOUNCE = 0.15  # s
_THRUST_CUT_TIME = 0.3  # s: thrust ramps to idle after ground contact (PX4 limits thrust during landing)
_LANDED_DEBOUNCE = 0.25  # s of stillness at idle thrust before "landed"
_STILL_XY = 0.5  # m/s
_STILL_RATE = 0.5  # rad/s
_TAKEOFF_DONE_TOL = 0.2  # m: AUTO.TAKEOFF hands over to AUTO.LOITER within this of the altitude
_RTL_ACCEPT_RADIUS = 0.5  # m: RTL / mission LAND start descending this close to the landing point


class FlightController:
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
        self._init_runtime_state()
        self._apply_params()

    def _init_runtime_state(self) -> None:
        """Boot state: disarmed, AUTO.LOITER, no stream, nothing known about the ground yet."""
        self._mode = FlightMode.AUTO_LOITER  # PX4 boots in Hold when it has a position
        self._mode_init = True
        self._armed = False
        self._arm_t = 0.0
        self._has_flown = False
        self._landed: Optional[bool] = None  # None until the first update
        self._landed_since = 0.0
        self._still_timer = 0.0
        self._home: Optional[Vec3] = None
        self._home_user = False  # set_home() since the last disarm: arming keeps it

        # Offboard stream and resolved offboard targets.
        self._sp_times: Deque[float] = deque(maxlen=2)
        self._last_sp: Optional[Setpoint] = None
        self._att_sp: Optional[AttitudeSetpoint] = None  # the newest setpoint is an attitude one when set
        self._rate_sp: Optional[Vec3] = None  # body rates the rate loop tracks directly (rate offboard)
        self._sp_pending = False
        self._last_sp_error = ""
        self._off_tp: OptVec3 = (None, None, None)
        self._off_tv: OptVec3 = (None, None, None)
        self._off_ta: OptVec3 = (None, None, None)
        self._off_yaw: Optional[float] = None
        self._off_yawrate = 0.0
        self._off_valid = False

        # Mode-specific state.
        self._hold_pos: Vec3 = (0.0, 0.0, 0.0)
        self._hold_yaw = 0.0
        self._loiter_override: Optional[Vec3] = None
        self._tko_alt: Optional[float] = None
        self._tko_target: Vec3 = (0.0, 0.0, 0.0)
        self._rtl_phase = "done"
        self._rtl_alt = 0.0
        self._mis = MissionRunner()
        self.camera = CameraTrigger()
        self._cruise_override: Optional[float] = None  # m/s, DO_CHANGE_SPEED as a command
        self._loiter_yaw: Optional[float] = None  # DO_REPOSITION heading
        # Manual control (MANUAL_CONTROL, a GCS virtual joystick): sticks and when they last arrived.
        self._man: Tuple[float, float, float, float] = (0.0, 0.0, 0.5, 0.0)
        self._man_t: Optional[float] = None

        self._tg = Targets()  # what the current mode asks of the position controller

        # Controller state.
        self._ctrl = "idle"  # idle (landed or disarmed), fly, contact (thrust cut after touchdown)
        self._tko_t0 = -math.inf
        self._contact_timer = 0.0
        self._contact_t0 = 0.0
        self._contact_thrust0 = 0.0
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
        self._landed = None
        self._still_timer = 0.0
        self._contact_timer = 0.0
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
        """Set a parameter after PX4's type and range checks; returns (ok, reason)."""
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
        if self._landed is None:
            return LandedState.UNDEFINED
        if self._landed:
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
    def mission_seq(self) -> int:
        """Index of the current mission item, -1 without a mission."""
        return self._mis.seq

    @property
    def mission_reached(self) -> int:
        """Index of the last mission item reached, -1 if none yet."""
        return self._mis.reached

    @property
    def mission_items(self) -> Tuple[MissionItem, ...]:
        """The uploaded mission (validated copies, map ENU)."""
        return self._mis.items

    @property
    def home(self) -> Optional[Vec3]:
        """Home position (map ENU, m), set at arming or by set_home(); None before the first update."""
        return self._home

    @property
    def last_setpoint(self) -> Optional[Setpoint]:
        """Last accepted offboard setpoint (validated, unresolved)."""
        return self._last_sp

    @property
    def last_setpoint_time(self) -> Optional[float]:
        """Sim time the last accepted offboard setpoint arrived, None if none yet."""
        return self._sp_times[-1] if self._sp_times else None

    @property
    def attitude_setpoint(self) -> Quat:
        """Attitude the controller is tracking (x, y, z, w), base_link -> map."""
        return self._q_sp

    @property
    def thrust_setpoint(self) -> float:
        """Collective thrust command, N (0 while disarmed or idle)."""
        return self._thrust_sp if self._armed and self._ctrl != "idle" else 0.0

    def offboard_stream_ok(self, t: float) -> bool:
        """PX4's offboard check: a setpoint arrived within the last COM_OF_LOSS_T (one setpoint is enough)."""
        ts = self._sp_times
        return bool(ts) and t < ts[-1] + float(self._params["COM_OF_LOSS_T"])

    # ------------------------------------------------------------------ commands

    def _log(self, t: float, msg: str) -> None:
        self.events.append(f"[t={t:.2f}s] {msg}")

    def _refuse(self, t: float, what: str, reason: str) -> Tuple[bool, str]:
        self._log(t, f"{what} refused: {reason}")
        return False, reason

    def _enter_mode(self, mode: FlightMode, t: float, why: str = "") -> None:
        if mode is not self._mode:
            self._log(t, f"mode {self._mode.value} -> {mode.value}" + (f" ({why})" if why else ""))
        self._mode = mode
        self._mode_init = True
        self._next_outer = -math.inf  # run the mode logic on the next update

    def set_mode(self, mode_str: str, t: float) -> Tuple[bool, str]:
        """Switch flight mode (mavros SetMode custom_mode string, case-insensitive)."""
        if not isinstance(mode_str, str):
            return self._refuse(t, "mode change", f"mode must be a string, got {type(mode_str).__name__}")
        name = mode_str.strip().upper()
        valid = ", ".join(m.value for m in FlightMode)
        if name in UNSUPPORTED_PX4_MODES:
            return self._refuse(t, f"mode {name}", f"mode {name} is not supported by this simulator "
                                                   f"(supported: {valid})")
        try:
            mode = FlightMode(name)
        except ValueError:
            return self._refuse(t, "mode change", f"unknown mode {mode_str!r}; valid modes: {valid}")
        if mode is FlightMode.OFFBOARD and not self.offboard_stream_ok(t):
            return self._refuse(t, "mode OFFBOARD", "no offboard setpoint within COM_OF_LOSS_T "
                                                    f"({float(self._params['COM_OF_LOSS_T']):g} s)")
        if mode is FlightMode.AUTO_MISSION and not self._mis.items:
            return self._refuse(t, "mode AUTO.MISSION", "no mission uploaded")
        infeasible = infeasible_reason(self._mis.items) if mode is FlightMode.AUTO_MISSION else None
        if infeasible:
            return self._refuse(t, "mode AUTO.MISSION", infeasible)
        if mode is FlightMode.AUTO_RTL and self._home is None:
            return self._refuse(t, "mode AUTO.RTL", "no home position")
        if mode is FlightMode.AUTO_MISSION and self._mode is not FlightMode.AUTO_MISSION:
            self._mis.restart_if_finished()
        self._enter_mode(mode, t, "commanded")
        return True, f"mode {mode.value}"

    def arm(self, t: float, force: bool = False) -> Tuple[bool, str]:
        """Arm; PX4 rules unless force (the caller maps MAVLink's 21196 magic to force)."""
        if self._armed:
            return True, "already armed"
        if not force:
            if self._landed is None:
                return self._refuse(t, "arming", "no vehicle state yet")
            if not self._landed:
                return self._refuse(t, "arming", "not landed")
            if self._mode not in ARMABLE_MODES:
                return self._refuse(t, "arming", f"mode {self._mode.value} is not armable")
            if self._mode is FlightMode.OFFBOARD and not self.offboard_stream_ok(t):
                return self._refuse(t, "arming", "no offboard setpoint stream")
        self._armed = True
        self._arm_t = t
        self._has_flown = not self._landed  # a forced in-air arming counts as flying (COM_DISARM_LAND applies)
        self._reset_integrators()
        st = self._st
        if st is not None and self._landed and not self._home_user:
            self._home = st.position
            self._log(t, "home set to ({:.2f}, {:.2f}, {:.2f})".format(*st.position))
        # In-air (forced) arming flies straight away; on the ground the motors idle until a climb request.
        self._ctrl = "idle" if self._landed else "fly"
        self._tko_t0 = -math.inf
        self._mode_init = True
        self._next_outer = -math.inf
        self._log(t, "armed" + (" (forced)" if force else ""))
        return True, "armed"

    def disarm(self, t: float, force: bool = False) -> Tuple[bool, str]:
        """Disarm; only when landed unless force."""
        if not self._armed:
            return True, "already disarmed"
        if not force and not self._landed:
            return self._refuse(t, "disarming", "not landed (use force to disarm in the air)")
        self._do_disarm(t, "forced" if force else "commanded")
        return True, "disarmed"

    def _do_disarm(self, t: float, why: str) -> None:
        self._armed = False
        self._cruise_override = None
        self._ctrl = "idle"
        self._home_user = False
        self._reset_integrators()
        self._log(t, f"disarmed ({why})")

    def takeoff(self, t: float, altitude: Optional[float] = None) -> Tuple[bool, str]:
        """NAV_TAKEOFF: AUTO.TAKEOFF to `altitude` m above the ground (default MIS_TAKEOFF_ALT); arms if landed."""
        alt = float(self._params["MIS_TAKEOFF_ALT"]) if altitude is None else altitude
        valid = (not isinstance(alt, bool) and isinstance(alt, numbers.Real) and math.isfinite(alt)
                 and 0.5 <= alt <= 1000.0)
        if not valid:
            return self._refuse(t, "takeoff", f"takeoff altitude must be within [0.5, 1000] m, got {altitude!r}")
        if self._landed is None:
            return self._refuse(t, "takeoff", "no vehicle state yet")
        if not self._armed and not self._landed:
            return self._refuse(t, "takeoff", "not landed")
        self._tko_alt = float(alt)
        self._enter_mode(FlightMode.AUTO_TAKEOFF, t, f"takeoff to {alt:.1f} m")
        if not self._armed:
            ok, reason = self.arm(t)
            if not ok:
                return False, reason
        return True, f"taking off to {alt:.1f} m"

    def land(self, t: float) -> Tuple[bool, str]:
        """NAV_LAND: AUTO.LAND at the current position."""
        return self.set_mode(FlightMode.AUTO_LAND.value, t)

    def return_to_launch(self, t: float) -> Tuple[bool, str]:
        """NAV_RETURN_TO_LAUNCH: AUTO.RTL."""
        return self.set_mode(FlightMode.AUTO_RTL.value, t)

    def set_home(self, position: Sequence[float]) -> Tuple[bool, str]:
        """Set home (map ENU, m); kept over the next arming (PX4 otherwise sets home at arming)."""
        try:
            x, y, z = (float(c) for c in position)
        except (TypeError, ValueError):
            return False, f"home must be 3 numbers, got {position!r}"
        if not all(math.isfinite(c) for c in (x, y, z)):
            return False, "home must be finite"
        self._home = (x, y, z)
        self._home_user = True
        return True, "home set to ({:.2f}, {:.2f}, {:.2f})".format(x, y, z)

    def set_setpoint(self, setpoint: Setpoint, t: float) -> Tuple[bool, str]:
        """Accept an offboard setpoint received at time t (also feeds the stream-rate check)."""
        try:
            if not isinstance(setpoint, Setpoint):
                raise SetpointError(f"expected a Setpoint, got {type(setpoint).__name__}")
            sp = validate_setpoint(setpoint)
        except SetpointError as e:
            reason = str(e)
            if reason != self._last_sp_error:  # a bad stream would flood the log otherwise
                self._log(t, f"setpoint rejected: {reason}")
                self._last_sp_error = reason
            return False, reason
        self._last_sp_error = ""
        self._sp_times.append(t)
        self._last_sp = sp
        if self._att_sp is not None:  # from attitude to position control: start the position loop afresh
            self._att_sp = self._rate_sp = None
            self._reset_integrators()
        if self._st is not None:
            self._resolve_setpoint(sp, self._st)
        else:
            self._sp_pending = True
        return True, "ok"

    def set_attitude_setpoint(self, setpoint: AttitudeSetpoint, t: float) -> Tuple[bool, str]:
        """Accept an offboard attitude / body-rate + thrust setpoint (PX4 attitude and rate offboard control)."""
        if not isinstance(setpoint, AttitudeSetpoint):
            return False, f"expected an AttitudeSetpoint, got {type(setpoint).__name__}"
        self._sp_times.append(t)
        self._att_sp = setpoint
        self._rate_sp = setpoint.body_rates if setpoint.orientation is None else None
        return True, "ok"

    def set_manual_control(self, x: float, y: float, z: float, r: float, t: float) -> Tuple[bool, str]:
        """Sticks of a GCS virtual joystick (MANUAL_CONTROL scaled): x forward, y right, r yaw right, -1..1;
        z throttle 0..1 (0.5 = hold the altitude). Used in POSCTL and ALTCTL."""
        vals = (x, y, z, r)
        if not all(isinstance(v, numbers.Real) and math.isfinite(v) for v in vals):
            return False, f"manual control must be finite numbers, got {vals}"
        clip = lambda v, lo, hi: lo if v < lo else (hi if v > hi else float(v))  # noqa: E731
        self._man = (clip(x, -1.0, 1.0), clip(y, -1.0, 1.0), clip(z, 0.0, 1.0), clip(r, -1.0, 1.0))
        self._man_t = t
        return True, "ok"

    def set_cruise_speed(self, speed: Optional[float], t: float) -> Tuple[bool, str]:
        """DO_CHANGE_SPEED: horizontal speed of the AUTO modes (None or <= 0: back to MPC_XY_CRUISE)."""
        if speed is not None and not (isinstance(speed, numbers.Real) and math.isfinite(speed)):
            return self._refuse(t, "speed change", f"speed must be a finite number, got {speed!r}")
        value = float(speed) if speed is not None and speed > 0.0 else None
        if value is not None and value > float(self._params["MPC_XY_VEL_MAX"]):
            value = float(self._params["MPC_XY_VEL_MAX"])
        self._cruise_override = value
        if self._mode is FlightMode.AUTO_MISSION:
            self._mis.cruise_speed = value
        self._log(t, f"cruise speed {'%.2f m/s' % value if value else 'MPC_XY_CRUISE'}")
        return True, f"cruise speed {value if value else 'default'}"

    def reposition(self, target: Sequence[Optional[float]], yaw: Optional[float], t: float) -> Tuple[bool, str]:
        """DO_REPOSITION: AUTO.LOITER flying to target (map ENU, an axis None = keep it), heading yaw or kept."""
        if not self._armed or self._landed or self._st is None:
            return self._refuse(t, "reposition", "the vehicle must be armed and in the air")
        pos = self._st.position
        try:
            goal = tuple(float(pos[i]) if target[i] is None else float(target[i]) for i in range(3))
        except (TypeError, ValueError, IndexError):
            return self._refuse(t, "reposition", f"target must be 3 numbers or None, got {target!r}")
        if not all(math.isfinite(c) for c in goal) or math.dist(goal, (0.0, 0.0, 0.0)) > 10000.0:
            return self._refuse(t, "reposition", f"target {goal} is not a finite point within 10 km")
        if yaw is not None and not math.isfinite(yaw):
            yaw = None
        self._loiter_override = goal  # type: ignore[assignment]
        self._loiter_yaw = None if yaw is None else wrap_pi(yaw)
        self._enter_mode(FlightMode.AUTO_LOITER, t, "reposition to ({:.1f}, {:.1f}, {:.1f})".format(*goal))
        return True, "repositioning"

    def upload_mission(self, items: Sequence[MissionItem]) -> Tuple[bool, str]:
        """Replace the mission; execution (re)starts at item 0. (False, reason) for an item PX4 refuses."""
        try:
            checked = checked_items(items)
        except MissionItemError as exc:
            return False, str(exc)
        self._mis.load(checked)
        self.mission_version += 1
        if self._mode is FlightMode.AUTO_MISSION:
            if checked:
                self._mode_init = True
                self._next_outer = -math.inf
            else:
                self._enter_mode(FlightMode.AUTO_LOITER, self._t_prev or 0.0, "mission cleared")
        return True, f"mission with {len(checked)} items"

    def set_mission_current(self, seq: int, t: float) -> Tuple[bool, str]:
        """Make item seq the current one (MISSION_SET_CURRENT); 0 restarts the mission. A running AUTO.MISSION
        flies to it at once."""
        items = self._mis.items
        if not items:
            return self._refuse(t, "mission set current", "no mission uploaded")
        if not 0 <= seq < len(items):
            return self._refuse(t, "mission set current", f"item {seq} out of range 0..{len(items) - 1}")
        if seq == 0:
            self._mis.load(items)
        else:
            self._mis.seq, self._mis.phase = seq, "start"
        if self._mode is FlightMode.AUTO_MISSION:
            self._mode_init = True
            self._next_outer = -math.inf
        self._log(t, f"mission item {seq} is current")
        return True, f"mission item {seq} is current"

    def clear_mission(self) -> Tuple[bool, str]:
        """Delete the mission (an active AUTO.MISSION falls back to AUTO.LOITER)."""
        self.upload_mission(())
        self._mis.phase = "done"
        return True, "mission cleared"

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
        if self._ctrl == "idle":
            return self._idle_cmd
        return self.rate.run(dt, state, self._q_sp, self._thrust_sp, self._yawrate_ff, self._rate_sp,
                             self._tg.lim_yawrate)

    def _reset_integrators(self) -> None:
        self.pos.reset()
        self.rate.reset()

    # ------------------------------------------------------------------ outer loop

    def _outer(self, t: float, dt: float, st: VehicleState, ground_height: float) -> None:
        """Mode logic, failsafes, land detector and position/velocity control."""
        px, py, pz = st.position
        vx, vy, vz = st.velocity
        yaw = yaw_of(st.orientation)
        hag = pz - ground_height - self._vp.rest_height  # height of the gear above the ground
        p = self._params

        if self._sp_pending and self._last_sp is not None:
            self._resolve_setpoint(self._last_sp, st)
        if self._landed is None:  # first update, or after a teleport
            self._landed = hag < _CONTACT_HEIGHT and abs(vz) < _CONTACT_VZ
            self._landed_since = t
            if self._armed:
                self._ctrl = "idle" if self._landed else "fly"
        if self._home is None and self._landed:
            self._home = st.position

        self._failsafes(t)
        if self._mode_init:
            self._mode_init = False
            self._init_mode(t, st, yaw)
        self._mode_targets(t, dt, st, yaw)
        for image in self.camera.update(t, st.position, st.orientation):
            self.camera_images.append(image)

        # --- land detector / control phase -------------------------------------------------------
        still = (abs(vz) < _CONTACT_VZ and vx * vx + vy * vy < _STILL_XY * _STILL_XY
                 and sum(w * w for w in st.angular_velocity) < _STILL_RATE * _STILL_RATE)
        if not self._armed:
            self._ctrl = "idle"
            if self._landed:
                if hag > _LIFTOFF_HEIGHT:  # e.g. the simulator moved the vehicle
                    self._set_landed(False, t)
            elif hag < _CONTACT_HEIGHT and still:
                self._still_timer += dt
                if self._still_timer >= _LANDED_DEBOUNCE:
                    self._set_landed(True, t)
            else:
                self._still_timer = 0.0
        else:
            tpz = self._tg.tp[2]
            tvz = self._tg.tv[2]
            climb = ((tpz is not None and tpz > pz + _TAKEOFF_TRIGGER_HEIGHT)
                     or (tpz is None and tvz is not None and tvz > TAKEOFF_TRIGGER_VEL)
                     or (tpz is None and tvz is None and (self._tg.ta[2] or 0.0) > 0.5))
            if self._attitude_offboard():  # attitude/rate offboard: more thrust than the weight lifts off
                climb = self._att_thrust_n() > self._vp.hover_thrust
                self.pos.vsp_z = -1.0 if self._att_thrust_n() < 0.9 * self._vp.hover_thrust else 0.0
            if self._ctrl == "idle":
                if climb:
                    self._ctrl = "fly"
                    self._tko_t0 = t
                    self._reset_integrators()
                    self.pos.yaw_sp = yaw
                    self._log(t, "takeoff: spooling up")
            elif self._ctrl == "fly":
                if self._landed:
                    if hag > _LIFTOFF_HEIGHT or vz > 0.3:
                        self._set_landed(False, t)
                    elif not climb:
                        self._ctrl = "idle"
                elif hag < _CONTACT_HEIGHT and abs(vz) < _CONTACT_VZ and self.pos.vsp_z < -0.02:
                    self._contact_timer += dt
                    if self._contact_timer >= _CONTACT_DEBOUNCE:
                        self._ctrl = "contact"
                        self._contact_t0 = t
                        self._contact_thrust0 = self._thrust_sp
                        self._still_timer = 0.0
                else:
                    self._contact_timer = 0.0
            if self._ctrl == "contact":
                if climb or hag > _LIFTOFF_HEIGHT or abs(vz) > 2.0 * _CONTACT_VZ:
                    self._ctrl = "fly"  # not on the ground after all, or asked to climb again
                    self._contact_timer = 0.0
                elif t - self._contact_t0 >= _THRUST_CUT_TIME and still:
                    self._still_timer += dt
                    if self._still_timer >= _LANDED_DEBOUNCE:
                        self._set_landed(True, t)
                        self._ctrl = "idle"
                else:
                    self._still_timer = 0.0

            # Auto-disarm (PX4 commander).
            if self._landed and self._ctrl == "idle":
                if self._has_flown:
                    lim = float(p["COM_DISARM_LAND"])
                    if lim > 0.0 and t - self._landed_since >= lim:
                        self._do_disarm(t, f"auto: landed for {lim:g} s (COM_DISARM_LAND)")
                else:
                    lim = float(p["COM_DISARM_PRFLT"])
                    if lim > 0.0 and t - self._arm_t >= lim:
                        self._do_disarm(t, f"auto: no takeoff within {lim:g} s of arming (COM_DISARM_PRFLT)")

        if self._armed and self._ctrl == "fly" and self._attitude_offboard():
            self._attitude_control(st, yaw)
        elif self._armed and self._ctrl == "fly":
            self._rate_sp = None
            self._q_sp, self._thrust_sp, self._yawrate_ff = self.pos.run(t, dt, st, yaw, self._tg, self._landed,
                                                                         self._tko_t0)
        elif self._armed and self._ctrl == "contact":
            # Touchdown: level, ramp the thrust to idle, forget the integrators (PX4 limits thrust on landing).
            frac = max(0.0, 1.0 - (t - self._contact_t0) / _THRUST_CUT_TIME)
            self._thrust_sp = self._contact_thrust0 * frac
            self._q_sp = (0.0, 0.0, math.sin(0.5 * self.pos.yaw_sp), math.cos(0.5 * self.pos.yaw_sp))
            self._yawrate_ff = 0.0
            self.pos.clear_integrators()
        else:
            self._thrust_sp = 0.0
            self._q_sp = (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))
            self.pos.yaw_sp = yaw
            self.rate.hold(st)

    def _manual_live(self, t: float) -> bool:
        """A MANUAL_CONTROL stream is there (the last message within COM_RC_LOSS_T)."""
        return self._man_t is not None and t - self._man_t <= float(self._params["COM_RC_LOSS_T"])

    def _failsafes(self, t: float) -> None:
        """PX4 commander's offboard-loss and manual-control-loss failsafes (armed vehicles)."""
        if not self._armed:
            return
        p = self._params
        if self._mode is FlightMode.OFFBOARD:
            age = t - self._sp_times[-1] if self._sp_times else math.inf
            if age > float(p["COM_OF_LOSS_T"]):
                act = int(p["COM_OBL_RC_ACT"])
                self._failsafe_to(self._offboard_loss_mode(act, t), t, f"failsafe: offboard setpoints lost for "
                                                                       f"{age:.2f} s, COM_OBL_RC_ACT={act}")
        elif self._mode in MANUAL_MODES and self._man_t is not None and not self._manual_live(t):
            act = int(p["NAV_RCL_ACT"])
            self._man_t = None  # the loss is handled once; new sticks make the link live again
            target = {1: FlightMode.AUTO_LOITER, 2: FlightMode.AUTO_RTL, 3: FlightMode.AUTO_LAND}.get(act, self._mode)
            if act in (5, 6):
                self._failsafe_to(None, t, f"failsafe: manual control lost, NAV_RCL_ACT={act}")
            elif target is not self._mode:
                self._failsafe_to(self._rtl_or_land(target), t, f"failsafe: manual control lost, NAV_RCL_ACT={act}")
            else:
                self._log(t, f"manual control lost, NAV_RCL_ACT={act}: sticks centred")

    def _offboard_loss_mode(self, act: int, t: float) -> Optional[FlightMode]:
        """COM_OBL_RC_ACT -> mode (None = cut the motors); manual modes need sticks, else Hold (as PX4 without RC)."""
        live = self._manual_live(t)
        if act == 0:
            return FlightMode.POSCTL if live else FlightMode.AUTO_LOITER
        if act in (1, 2):
            return FlightMode.ALTCTL if live else FlightMode.AUTO_LOITER
        if act == 3:
            return self._rtl_or_land(FlightMode.AUTO_RTL)
        if act == 4:
            return FlightMode.AUTO_LAND
        return None if act in (6, 7) else FlightMode.AUTO_LOITER

    def _rtl_or_land(self, mode: FlightMode) -> FlightMode:
        return FlightMode.AUTO_LAND if mode is FlightMode.AUTO_RTL and self._home is None else mode

    def _failsafe_to(self, mode: Optional[FlightMode], t: float, why: str) -> None:
        if mode is None:
            self._do_disarm(t, why + " (terminate / disarm)")
        else:
            self._enter_mode(mode, t, why)

    def _attitude_offboard(self) -> bool:
        return self._mode is FlightMode.OFFBOARD and self._att_sp is not None

    def _att_thrust_n(self) -> float:
        """Collective thrust (N) of the attitude setpoint: MPC_THR_HOVER balances the weight, linear, clipped."""
        thr = self._att_sp.thrust if self._att_sp is not None else 0.0
        newtons = thr / float(self._params["MPC_THR_HOVER"]) * self._vp.hover_thrust
        return min(newtons, self._vp.max_total_thrust)

    def _attitude_control(self, st: VehicleState, yaw: float) -> None:
        """Attitude / rate offboard: the setpoint goes straight to the attitude and rate loops (no position loop)."""
        sp = self._att_sp
        assert sp is not None
        self._thrust_sp = self._att_thrust_n()
        self.pos.clear_integrators()
        if sp.orientation is None:
            self._rate_sp = sp.body_rates
            self._q_sp = st.orientation
            self._yawrate_ff = 0.0
        else:
            self._rate_sp = None
            self._q_sp = sp.orientation
            self._yawrate_ff = sp.body_rates[2]
        self.pos.yaw_sp = yaw

    def _set_landed(self, landed: bool, t: float) -> None:
        self._landed = landed
        self._still_timer = 0.0
        self._contact_timer = 0.0
        if landed:
            self._landed_since = t
            self._log(t, "landed")
            if self._home is None and self._st is not None:
                self._home = self._st.position  # PX4 sets home once it has a position on the ground
            if self._mode is FlightMode.AUTO_MISSION:
                self._mis.on_landed(t, self)
        else:
            if self._armed:
                self._has_flown = True
            self._log(t, "in air")

    # ------------------------------------------------------------------ modes

    def _init_mode(self, t: float, st: VehicleState, yaw: float) -> None:
        """Capture the references a mode holds from the moment it is entered (or the vehicle armed)."""
        m = self._mode
        px, py, pz = st.position
        p = self._params
        rest = self._vp.rest_height
        self._hold_pos = (px, py, pz)
        self._hold_yaw = yaw
        self.pos.yaw_sp = yaw
        if m is FlightMode.AUTO_LOITER or m in MANUAL_MODES:
            if self._loiter_override is not None:
                self._hold_pos = self._loiter_override
            if self._loiter_yaw is not None:
                self._hold_yaw = self._loiter_yaw
            self._loiter_override = self._loiter_yaw = None
        elif m is FlightMode.AUTO_TAKEOFF:
            alt = float(p["MIS_TAKEOFF_ALT"]) if self._tko_alt is None else self._tko_alt
            if self._landed or self._home is None:
                tz = pz - rest + alt  # the vehicle stands on the ground it takes off from
            else:
                tz = max(self._home[2] - rest + alt, pz)
            self._tko_target = (px, py, tz)
            if self._armed:
                self._tko_alt = None  # a takeoff() altitude applies to this takeoff only
        elif m is FlightMode.AUTO_RTL:
            home = self._home if self._home is not None else (px, py, pz)
            self._rtl_alt = max(pz, home[2] + float(p["RTL_RETURN_ALT"]))
            self._rtl_phase = "done" if self._landed else "climb"
        elif m is FlightMode.AUTO_MISSION:
            self._mis.engage(t, st.position, self)

    # MissionHost: what the mission runner asks of the controller.

    @property
    def landed(self) -> Optional[bool]:
        """Land detector state (None until the first update)."""
        return self._landed

    @property
    def rest_height(self) -> float:
        return self._vp.rest_height

    def log(self, t: float, msg: str) -> None:
        self._log(t, msg)

    def mission_item_reached(self, seq: int) -> None:
        self._reached_serial += 1
        self._reached_log.append((self._reached_serial, seq))

    def reached_since(self, cursor: int) -> Tuple[int, List[int]]:
        """Mission items reached after `cursor` (a serial number; 0 = since boot), and the new cursor. Several
        items can be reached in one step (DO items); each consumer (mavros side, MAVLink) keeps its own cursor."""
        items = [seq for serial, seq in self._reached_log if serial > cursor]
        return self._reached_serial, items

    def mission_rtl(self, t: float, why: str) -> None:
        self._enter_mode(FlightMode.AUTO_RTL, t, why)

    def mission_set_home(self, position: Vec3, t: float) -> None:
        ok, reason = self.set_home(position)
        self._log(t, reason)

    def camera_command(self, command: int, params: Sequence[float], t: float) -> str:
        return self.camera.command(command, params, t)

    def _mode_targets(self, t: float, dt: float, st: VehicleState, yaw: float) -> None:
        """Targets and limits of the position controller for the current mode."""
        p = self._params
        m = self._mode
        px, py, pz = st.position
        xy_max = float(p["MPC_XY_VEL_MAX"])
        cruise = self._mis.cruise_speed if m is FlightMode.AUTO_MISSION else None
        cruise = cruise or self._cruise_override or float(p["MPC_XY_CRUISE"])
        self._tg.lim_xy = min(cruise, xy_max)
        self._tg.lim_up = float(p["MPC_Z_VEL_MAX_UP"])
        self._tg.lim_dn = float(p["MPC_Z_VEL_MAX_DN"])
        self._tg.lim_yawrate = math.radians(float(p["MPC_YAWRAUTO_MAX"]))
        self._tg.tv = (0.0, 0.0, 0.0)
        self._tg.ta = (None, None, None)
        self._tg.yawrate = 0.0
        self._tg.yaw = self._hold_yaw
        hold = self._hold_pos

        if m is FlightMode.OFFBOARD:
            self._tg.lim_xy = xy_max
            self._tg.lim_yawrate = math.radians(float(p["MC_YAWRATE_MAX"]))
            if self._off_valid:
                self._tg.tp, self._tg.tv, self._tg.ta = self._off_tp, self._off_tv, self._off_ta
                self._tg.yaw, self._tg.yawrate = self._off_yaw, self._off_yawrate
            else:
                self._tg.tp = hold
        elif m is FlightMode.AUTO_LOITER:
            self._tg.tp = hold
        elif m in MANUAL_MODES:
            self._tg.lim_xy = xy_max
            self._tg.tp = hold
            self._manual_targets(st, yaw)
        elif m is FlightMode.AUTO_LAND:
            self._tg.tp = (hold[0], hold[1], None)
            self._tg.tv = (0.0, 0.0, -float(p["MPC_LAND_SPEED"]))
        elif m is FlightMode.AUTO_TAKEOFF:
            tgt = self._tko_target
            self._tg.tp = tgt
            self._tg.lim_up = float(p["MPC_TKO_SPEED"])
            if self._armed and not self._landed and abs(pz - tgt[2]) < _TAKEOFF_DONE_TOL:
                self._loiter_override = tgt
                self._enter_mode(FlightMode.AUTO_LOITER, t, f"takeoff complete at {tgt[2]:.2f} m")
        elif m is FlightMode.AUTO_RTL:
            self._rtl_targets(t, st)
        elif m is FlightMode.AUTO_MISSION:
            self._mission_targets(t, st)

    def _manual_targets(self, st: VehicleState, yaw: float) -> None:
        """POSCTL / ALTCTL from sticks (PX4's stick mapping, simplified): a centred stick holds what it controls.

        POSCTL: forward/right sticks -> horizontal velocity (MPC_VEL_MANUAL) in the heading frame; ALTCTL: the same
        sticks -> tilt (MPC_MAN_TILT_MAX), i.e. an acceleration, and no horizontal position hold. Both: throttle
        -> climb rate (MPC_Z_VEL_MAX_UP / _DN), yaw stick -> yaw rate (MPC_MAN_Y_MAX). Deadzone MPC_HOLD_DZ. The
        hold position and heading follow the vehicle while a stick is out, so releasing it holds where it is.
        """
        p = self._params
        px, py, pz = st.position
        x, y, z, r = self._man if self._man_t is not None else (0.0, 0.0, 0.5, 0.0)
        dz = float(p["MPC_HOLD_DZ"])
        fwd, right, climb, yaw_in = (v if abs(v) > dz else 0.0 for v in (x, y, (z - 0.5) * 2.0, r))
        hx, hy, hz = self._hold_pos
        tp: List[Optional[float]] = [hx, hy, hz]
        tv: List[Optional[float]] = [0.0, 0.0, 0.0]
        ta: List[Optional[float]] = [None, None, None]
        c, s_ = math.cos(yaw), math.sin(yaw)
        east, north = fwd * c + right * s_, fwd * s_ - right * c  # "right" is the heading minus 90 deg
        if self._mode is FlightMode.ALTCTL:
            a = GRAVITY * math.tan(math.radians(float(p["MPC_MAN_TILT_MAX"])))
            tp[0] = tp[1] = tv[0] = tv[1] = None
            ta[0], ta[1] = a * east, a * north
        elif fwd or right:
            v = float(p["MPC_VEL_MANUAL"])
            tp[0] = tp[1] = None
            tv[0], tv[1] = v * east, v * north
            hx, hy = px, py
        if climb:
            tp[2] = None
            tv[2] = climb * float(p["MPC_Z_VEL_MAX_UP"] if climb > 0.0 else p["MPC_Z_VEL_MAX_DN"])
            hz = pz
        self._hold_pos = (hx, hy, hz)
        self._tg.tp, self._tg.tv, self._tg.ta = tuple(tp), tuple(tv), tuple(ta)  # type: ignore[assignment]
        if yaw_in:
            self._tg.yaw, self._tg.yawrate = None, -yaw_in * math.radians(float(p["MPC_MAN_Y_MAX"]))
            self._hold_yaw = yaw
        self._tg.lim_yawrate = math.radians(float(p["MPC_MAN_Y_MAX"]))

    def _rtl_targets(self, t: float, st: VehicleState) -> None:
        p = self._params
        px, py, pz = st.position
        home = self._home if self._home is not None else self._hold_pos
        phase = self._rtl_phase
        if phase == "climb":
            self._tg.tp = (self._hold_pos[0], self._hold_pos[1], self._rtl_alt)
            if pz >= self._rtl_alt - float(p["NAV_MC_ALT_RAD"]):
                phase = self._rtl_phase = "return"
                self._log(t, f"RTL: returning at {self._rtl_alt:.1f} m")
        if phase == "return":
            self._tg.tp = (home[0], home[1], self._rtl_alt)
            if math.hypot(home[0] - px, home[1] - py) < _RTL_ACCEPT_RADIUS:
                phase = self._rtl_phase = "land"
                self._log(t, "RTL: landing at home")
        if phase == "land":
            self._tg.tp = (home[0], home[1], None)
            self._tg.tv = (0.0, 0.0, -float(p["MPC_LAND_SPEED"]))
        elif phase == "done":
            self._tg.tp = (px, py, pz) if self._landed else self._hold_pos

    def _mission_targets(self, t: float, st: VehicleState) -> None:
        p = self._params
        m = self._mis
        px, py, pz = st.position
        if m.yaw is not None:
            self._tg.yaw = m.yaw
        if not self._armed:
            self._tg.tp = (px, py, pz)
            return
        phase, tgt = m.phase, m.target
        alt_rad = float(p["NAV_MC_ALT_RAD"])
        if phase in ("takeoff", "pre_takeoff"):
            self._tg.tp = tgt
            self._tg.lim_up = float(p["MPC_TKO_SPEED"])
            if not self._landed and abs(pz - tgt[2]) < alt_rad:
                if phase == "takeoff":
                    m.advance(t, st.position, self)
                else:
                    it = m.items[m.seq]
                    m.phase = "goto"
                    m.target = (it.x, it.y, it.z)
        elif phase == "goto":
            self._tg.tp = tgt
            self._mission_goto(t, st, m.items[m.seq], alt_rad)
        elif phase == "hold":
            self._tg.tp = tgt
            if t >= m.hold_until:
                m.advance(t, st.position, self)
        elif phase == "land":
            self._tg.tp = (tgt[0], tgt[1], None)
            self._tg.tv = (0.0, 0.0, -float(p["MPC_LAND_SPEED"]))
        else:  # done (or not started): hold the last target
            self._tg.tp = tgt if not self._landed else (px, py, pz)

    def _mission_goto(self, t: float, st: VehicleState, it: MissionItem, alt_rad: float) -> None:
        """Flying to a position item: on arrival land, loiter, hold or go on (PX4's acceptance rules)."""
        m = self._mis
        px, py, pz = st.position
        tgt = m.target
        radius = it.acceptance_radius if it.acceptance_radius else float(self._params["NAV_ACC_RAD"])
        if it.command == MissionCommand.NAV_LAND:
            radius = min(radius, _RTL_ACCEPT_RADIUS)  # descend on top of the landing point, like RTL
        if math.hypot(tgt[0] - px, tgt[1] - py) >= radius or abs(tgt[2] - pz) >= alt_rad:
            return
        cmd = it.command
        if cmd == MissionCommand.NAV_LAND:
            m.phase = "land"
            self._log(t, f"mission item {m.seq}: landing")
        elif cmd == MissionCommand.NAV_LOITER_UNLIM:
            m.mark_reached(t, self, "loitering")
            m.phase = "hold"
            m.hold_until = math.inf
        elif it.hold_time > 0.0:
            m.mark_reached(t, self, f"holding {it.hold_time:g} s")
            m.phase = "hold"
            m.hold_until = t + it.hold_time
        else:
            m.advance(t, st.position, self)

    # ------------------------------------------------------------------ offboard setpoints

    def _resolve_setpoint(self, sp: Setpoint, st: VehicleState) -> None:
        """Turn a setpoint into map-frame targets using the state at reception (PX4 semantics)."""
        self._sp_pending = False
        px, py, pz = st.position
        yaw = yaw_of(st.orientation)
        frame = sp.frame
        body = frame is SetpointFrame.BODY or frame is SetpointFrame.BODY_OFFSET
        offset = frame is not SetpointFrame.LOCAL
        c = math.cos(yaw)
        s = math.sin(yaw)

        def horizontal(x: Optional[float], y: Optional[float]) -> Tuple[Optional[float], Optional[float]]:
            if x is None or y is None:
                return None, None
            return (c * x - s * y, s * x + c * y) if body else (x, y)

        tpx = tpy = tpz = None
        if sp.position is not None:
            x, y, z = sp.position
            tpx, tpy = horizontal(x, y)
            if tpx is not None and offset:
                tpx += px
                tpy += py
            if z is not None:
                tpz = z + pz if offset else z
        tvx = tvy = tvz = None
        if sp.velocity is not None:
            tvx, tvy = horizontal(sp.velocity[0], sp.velocity[1])
            tvz = sp.velocity[2]
        tax = tay = taz = None
        if sp.acceleration is not None:
            tax, tay = horizontal(sp.acceleration[0], sp.acceleration[1])
            taz = sp.acceleration[2]

        # Axes the setpoint leaves free hold their position (the previous target, else the current one).
        prev = self._off_tp if self._off_valid else (None, None, None)
        if tpx is None and tvx is None and tax is None:
            tpx, tpy = (prev[0], prev[1]) if prev[0] is not None else (px, py)
        if tpz is None and tvz is None and taz is None:
            tpz = prev[2] if prev[2] is not None else pz
        if sp.yaw is not None:
            tyaw: Optional[float] = sp.yaw
        elif sp.yaw_rate is not None:
            tyaw = None  # integrate the yaw rate
        else:
            tyaw = self._off_yaw if (self._off_valid and self._off_yaw is not None) else yaw
        if tyaw is None and self._off_yaw is not None:
            self.pos.yaw_sp = yaw  # start integrating from the current heading
        self._off_tp = (tpx, tpy, tpz)
        self._off_tv = (tvx, tvy, tvz)
        self._off_ta = (tax, tay, taz)
        self._off_yaw = tyaw
        self._off_yawrate = sp.yaw_rate if sp.yaw_rate is not None else 0.0
        self._off_valid = True
