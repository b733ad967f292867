"""The flight modes' half of the flight controller: what each PX4 mode asks of the position controller.

FlightController inherits from :class:`FlightModes`; the state it reads and writes is the controller's (mode,
hold references, the mission runner, the offboard input, the sticks). Per mode: OFFBOARD (the resolved offboard
targets), AUTO.LOITER (hold, or fly to a DO_REPOSITION point), POSCTL / ALTCTL (sticks from MANUAL_CONTROL),
AUTO.TAKEOFF, AUTO.LAND, AUTO.RTL (climb, return, land) and AUTO.MISSION (the mission runner). Frames map ENU.
"""
from __future__ import annotations

import math
import numbers
from typing import List, Optional, Sequence, Tuple

from uav_common.frames import Vec3, wrap_pi
from ..vehicle import GRAVITY, VehicleState
from .bounds import MAX_POSITION_NORM, position_problem
from .camera_trigger import CameraTrigger
from .mission import LAND_ACCEPT_RADIUS, MissionRunner
from .profiles import land_descent_speed, rtl_return_altitude
from .commander import SEVERITY_CRITICAL, SEVERITY_INFO
from .modes import MANUAL_MODES, FlightMode


class FlightModes:
    """Mode entry, mode targets and the mode commands (sticks, cruise speed, reposition) of FlightController."""

    def _init_mode_state(self) -> None:
        """Boot state of the modes: hold references, takeoff, RTL, mission, camera, sticks."""
        self._hold_pos: Vec3 = (0.0, 0.0, 0.0)
        self._hold_yaw = 0.0
        self._loiter_override: Optional[Vec3] = None
        self._tko_z: Optional[float] = None  # NAV_TAKEOFF's target (map z, m); None = MIS_TAKEOFF_ALT above here
        self._tko_target: Vec3 = (0.0, 0.0, 0.0)
        self._tko_said: Tuple[str, float] = ("", math.nan)  # the last takeoff STATUSTEXT and its target
        self._rtl_phase = "done"
        self._rtl_alt = 0.0
        self._rtl_hold_until = math.inf
        self._mis = MissionRunner()
        self.camera = CameraTrigger()
        self._cruise_override: Optional[float] = None  # m/s, DO_CHANGE_SPEED as a command
        self._loiter_yaw: Optional[float] = None  # DO_REPOSITION heading
        # Manual control (MANUAL_CONTROL, a GCS virtual joystick): the last sticks (when they arrived: _man_link).
        self._man: Tuple[float, float, float, float] = (0.0, 0.0, 0.5, 0.0)


    def takeoff(self, t: float, target_z: Optional[float] = None) -> Tuple[bool, str]:
        """NAV_TAKEOFF: a change to AUTO.TAKEOFF only (arming is separate, as in PX4's commander). The target is
        ``target_z`` (map z, m: NAV_TAKEOFF's AMSL altitude in the local frame), None = MIS_TAKEOFF_ALT above the
        vehicle; a target below the vehicle is raised to where it is (navigator takeoff.cpp)."""
        if target_z is not None and not (isinstance(target_z, numbers.Real) and not isinstance(target_z, bool)
                                         and math.isfinite(target_z) and abs(target_z) <= MAX_POSITION_NORM):
            return self._refuse(t, "takeoff", f"takeoff altitude must be a finite number within "
                                              f"{MAX_POSITION_NORM:g} m of the origin, got {target_z!r}")
        if self.ld.landed is None:
            return self._refuse(t, "takeoff", "no vehicle state yet", temporary=True)
        ok, reason = self.set_mode(FlightMode.AUTO_TAKEOFF.value, t)
        if not ok:
            return False, reason
        self._tko_z = None if target_z is None else float(target_z)
        self._tko_said = ("", math.nan)
        self._mode_init = True  # a new takeoff command while in AUTO.TAKEOFF sets the new target (takeoff.cpp)
        return True, "taking off"

    def land(self, t: float) -> Tuple[bool, str]:
        """NAV_LAND: AUTO.LAND at the current position ("Landing at current position")."""
        ok, reason = self.set_mode(FlightMode.AUTO_LAND.value, t)
        if ok:
            self._px4_text(t, SEVERITY_INFO, "Landing at current position\t")
        return ok, reason

    def return_to_launch(self, t: float) -> Tuple[bool, str]:
        """NAV_RETURN_TO_LAUNCH: AUTO.RTL ("Returning to launch")."""
        ok, reason = self.set_mode(FlightMode.AUTO_RTL.value, t)
        if ok:
            self._px4_text(t, SEVERITY_INFO, "Returning to launch\t")
        return ok, reason

    def set_home(self, position: Sequence[float]) -> Tuple[bool, str]:
        """Set home (map ENU, m); kept over the next arming (PX4 otherwise sets home at arming)."""
        try:
            x, y, z = (float(c) for c in position)
        except (TypeError, ValueError):
            return False, f"home must be 3 numbers, got {position!r}"
        problem = position_problem("home", (x, y, z))
        if problem is not None:
            return False, problem
        self._home = (x, y, z)
        self._home_user = True
        return True, "home set to ({:.2f}, {:.2f}, {:.2f})".format(x, y, z)

    def set_manual_control(self, x: float, y: float, z: float, r: float, t: float) -> Tuple[bool, str]:
        """Sticks of a GCS virtual joystick (MANUAL_CONTROL scaled): x forward, y right, r yaw right, -1..1;
        z throttle 0..1 (0.5 = hold the altitude). Used in POSCTL and ALTCTL."""
        vals = (x, y, z, r)
        if not all(isinstance(v, numbers.Real) and math.isfinite(v) for v in vals):
            return False, f"manual control must be finite numbers, got {vals}"
        clip = lambda v, lo, hi: lo if v < lo else (hi if v > hi else float(v))  # noqa: E731
        self._man = (clip(x, -1.0, 1.0), clip(y, -1.0, 1.0), clip(z, 0.0, 1.0), clip(r, -1.0, 1.0))
        self._man_link.heard(self.link_clock.now(t))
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
        if not self._armed or self.ld.landed or self._st is None:
            return self._refuse(t, "reposition", "the vehicle must be armed and in the air")
        pos = self._st.position
        try:
            goal = tuple(float(pos[i]) if target[i] is None else float(target[i]) for i in range(3))
        except (TypeError, ValueError, IndexError):
            return self._refuse(t, "reposition", f"target must be 3 numbers or None, got {target!r}")
        problem = position_problem("reposition target", goal)
        if problem is not None:
            return self._refuse(t, "reposition", problem)
        if yaw is not None and not math.isfinite(yaw):
            yaw = None
        self._loiter_override = goal  # type: ignore[assignment]
        self._loiter_yaw = None if yaw is None else wrap_pi(yaw)
        self._enter_mode(FlightMode.AUTO_LOITER, t, "reposition to ({:.1f}, {:.1f}, {:.1f})".format(*goal))
        self._mode_init = True  # a new target restarts Hold, also when already in it
        return True, "repositioning"

    def _init_mode(self, t: float, st: VehicleState, yaw: float) -> None:
        """Capture the references a mode holds from the moment it is entered (or the vehicle armed)."""
        m = self._mode
        px, py, pz = st.position
        p = self._params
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
            self._tko_target = (px, py, self._takeoff_z(t, pz))
        elif m is FlightMode.AUTO_RTL:
            home = self._home if self._home is not None else (px, py, pz)
            self._rtl_alt = rtl_return_altitude(math.hypot(home[0] - px, home[1] - py), home[2], pz, p)
            self._rtl_phase = "done" if self.ld.landed else "climb"
            self._rtl_hold_until = math.inf
            if not self.ld.landed:  # rtl_direct.cpp: the altitude AMSL and above the destination, rounded up
                self._px4_text(t, SEVERITY_INFO,
                               f"RTL: start return at {math.ceil(self._rtl_alt + self.amsl_origin)} m "
                               f"({math.ceil(self._rtl_alt - home[2])} m above destination)\t")
        elif m is FlightMode.AUTO_MISSION:
            self._mis.engage(t, st.position, self)

    def _takeoff_z(self, t: float, pz: float) -> float:
        """AUTO.TAKEOFF's target height (map z) from where the vehicle is, as PX4's navigator sets it: the
        commanded altitude, MIS_TAKEOFF_ALT above the vehicle without one, never below the vehicle."""
        if self._tko_z is None:
            alt = float(self._params["MIS_TAKEOFF_ALT"])
            z, severity, text = pz + alt, SEVERITY_INFO, f"Using default takeoff altitude: {alt:.1f} m\t"
        elif self._tko_z < pz:
            z, severity, text = pz, SEVERITY_CRITICAL, "Already higher than takeoff altitude\t"
        else:
            z, severity, text = self._tko_z, None, ""
        if self._armed:
            self._tko_z = None  # a NAV_TAKEOFF altitude applies to this takeoff only
        key = (text, round(z, 1))
        if text and key != self._tko_said:
            self._px4_text(t, severity, text)
        self._tko_said = key
        return z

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
            off = self._off
            if off.valid:
                self._tg.tp, self._tg.tv, self._tg.ta = off.tp, off.tv, off.ta
                self._tg.yaw, self._tg.yawrate = off.yaw, off.yawrate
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
            self._tg.tv = (0.0, 0.0, -self.land_speed(pz))
        elif m is FlightMode.AUTO_TAKEOFF:
            tgt = self._tko_target
            self._tg.tp = tgt
            home_z = self._home[2] if self._home is not None else tgt[2]
            # FlightTaskAuto: MPC_TKO_SPEED below MPC_LAND_ALT1 above home, MPC_Z_V_AUTO_UP above it
            self._tg.lim_up = float(p["MPC_TKO_SPEED"] if pz - home_z < float(p["MPC_LAND_ALT1"])
                                    else p["MPC_Z_V_AUTO_UP"])
            if self._armed and not self.ld.landed and abs(pz - tgt[2]) < float(p["NAV_MC_ALT_RAD"]):
                self._loiter_override = tgt
                self._enter_mode(FlightMode.AUTO_LOITER, t, f"takeoff complete at {tgt[2]:.2f} m")
        elif m is FlightMode.AUTO_RTL:
            self._rtl_targets(t, st)
        elif m is FlightMode.AUTO_MISSION:
            self._mis.targets(t, st, self._tg, self._armed, self.ld.landed, self._params, self)

    def _manual_targets(self, st: VehicleState, yaw: float) -> None:
        """POSCTL / ALTCTL from sticks (PX4's stick mapping, simplified): a centred stick holds what it controls.

        POSCTL: forward/right sticks -> horizontal velocity (MPC_VEL_MANUAL) in the heading frame; ALTCTL: the same
        sticks -> tilt (MPC_MAN_TILT_MAX), i.e. an acceleration, and no horizontal position hold. Both: throttle
        -> climb rate (MPC_Z_VEL_MAX_UP / _DN), yaw stick -> yaw rate (MPC_MAN_Y_MAX). Deadzone MPC_HOLD_DZ. The
        hold position and heading follow the vehicle while a stick is out, so releasing it holds where it is.
        """
        p = self._params
        px, py, pz = st.position
        x, y, z, r = self._man if self.manual_control_ok(self._t_prev or 0.0) else (0.0, 0.0, 0.5, 0.0)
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
        """RTL (navigator rtl_direct.cpp): climb to the return altitude, fly home, then land; with RTL_LAND_DELAY
        set, first descend to RTL_DESCEND_ALT above home and wait that long (< 0: for ever)."""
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
            if math.hypot(home[0] - px, home[1] - py) < LAND_ACCEPT_RADIUS:
                delay = float(p["RTL_LAND_DELAY"])
                phase = self._rtl_phase = "descend" if delay != 0.0 else "land"
                if phase == "land":
                    self._px4_text(t, SEVERITY_INFO, "RTL: land at destination\t")
        if phase == "descend":
            loiter_z = min(home[2] + float(p["RTL_DESCEND_ALT"]), self._rtl_alt)
            self._tg.tp = (home[0], home[1], loiter_z)
            if abs(pz - loiter_z) < float(p["NAV_MC_ALT_RAD"]):
                delay = float(p["RTL_LAND_DELAY"])
                phase = self._rtl_phase = "hold"
                self._rtl_hold_until = t + delay if delay > 0.0 else math.inf
                if delay < 0.0:
                    self._px4_text(t, SEVERITY_INFO, "RTL: completed, loitering\t")
        if phase == "hold":
            self._tg.tp = (home[0], home[1], min(home[2] + float(p["RTL_DESCEND_ALT"]), self._rtl_alt))
            if t >= self._rtl_hold_until:
                phase = self._rtl_phase = "land"
                self._px4_text(t, SEVERITY_INFO, "RTL: land at destination\t")
        if phase == "land":
            self._tg.tp = (home[0], home[1], None)
            self._tg.tv = (0.0, 0.0, -self.land_speed(pz))
        elif phase == "done":
            self._tg.tp = (px, py, pz) if self.ld.landed else self._hold_pos

    def land_speed(self, z: float) -> float:
        """MissionHost: PX4's descent rate (m/s) of a landing at map height z (:mod:`.profiles`)."""
        home_z = self._home[2] if self._home is not None else 0.0
        return land_descent_speed(z - home_z, self._params)

    # Attitude / rate offboard: the setpoint goes to the attitude and rate loops as it is.

    def _attitude_offboard(self) -> bool:
        return self._mode is FlightMode.OFFBOARD and self._off.attitude is not None

    def _att_thrust_n(self) -> float:
        """Collective thrust (N) of the attitude setpoint: MPC_THR_HOVER balances the weight, linear, clipped."""
        thr = self._off.attitude.thrust if self._off.attitude is not None else 0.0
        newtons = thr / float(self._params["MPC_THR_HOVER"]) * self._vp.hover_thrust
        return min(newtons, self._vp.max_total_thrust)

    def _attitude_control(self, st: VehicleState, yaw: float) -> None:
        """Attitude / rate offboard: the setpoint goes straight to the attitude and rate loops (no position loop)."""
        sp = self._off.attitude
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
