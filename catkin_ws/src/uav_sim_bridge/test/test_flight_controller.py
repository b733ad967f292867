"""Closed-loop tests of the PX4-like flight controller against the reference plant (dynamics.py). No ROS.

The loop mirrors the simulator node: every 1/240 s the controller gets the true state and ground height,
returns rotor speeds, and the plant integrates them; offboard setpoints stream at 20 Hz like the thesis.
"""
from __future__ import annotations

import math
from typing import Callable, List, Optional, Tuple

import pytest

from uav_common.frames import quat_from_euler, wrap_pi, yaw_of
from uav_sim_bridge.dynamics import RigidBodyQuad
from uav_sim_bridge.fcu.controller import FlightController
from uav_sim_bridge.fcu.mission import MissionCommand, MissionItem
from uav_sim_bridge.fcu.modes import FlightMode, LandedState
from uav_sim_bridge.fcu.setpoints import (AttitudeSetpoint, Setpoint, SetpointError, SetpointFrame,
                                          attitude_setpoint_from_target, setpoint_from_position_target,
                                          validate_setpoint)
from uav_sim_bridge.vehicle import IRIS


DT = 1.0 / 240.0
SP_RATE_HZ = 20.0


class Sim:
    """Controller + plant, stepped at 240 Hz in simulated time."""

    def __init__(self, position: Optional[Tuple[float, float, float]] = None, yaw: float = 0.0) -> None:
        self.fc = FlightController()
        self.quad = RigidBodyQuad(position=position, yaw=yaw)
        self.step_count = 0
        self.t = 0.0

    def run(self, duration: float, setpoint: Optional[Setpoint] = None,
            until: Optional[Callable[["Sim"], bool]] = None,
            each_step: Optional[Callable[["Sim"], None]] = None) -> bool:
        """Step for `duration` s (streaming `setpoint` at 20 Hz); stop early once `until` holds."""
        every = int(round(1.0 / (SP_RATE_HZ * DT)))
        for _ in range(int(round(duration / DT))):
            if setpoint is not None and self.step_count % every == 0:
                ok, reason = self.fc.set_setpoint(setpoint, self.t)
                assert ok, reason
            cmd = self.fc.update(self.t, self.quad.vehicle_state(), self.quad.ground_height_here())
            self.quad.step(DT, cmd)
            self.step_count += 1
            self.t = self.step_count * DT
            if each_step is not None:
                each_step(self)
            if until is not None and until(self):
                return True
        return until is None

    @property
    def pos(self) -> Tuple[float, float, float]:
        return self.quad.position

    @property
    def speed(self) -> float:
        return math.sqrt(sum(v * v for v in self.quad.velocity))

    @property
    def yaw(self) -> float:
        return yaw_of(self.quad.orientation)

    def offboard_takeoff(self, z: float = 2.0, settle: float = 6.0) -> None:
        """Stream a hover setpoint, switch to OFFBOARD, arm and climb to z above the origin."""
        sp = Setpoint(position=(0.0, 0.0, z))
        self.run(0.2, sp)
        assert self.fc.set_mode("OFFBOARD", self.t) == (True, "mode OFFBOARD")
        ok, reason = self.fc.arm(self.t)
        assert ok, reason
        self.run(settle, sp)
        assert self.pos[2] == pytest.approx(z, abs=0.1)


def assert_holds(sim: Sim, target: Tuple[float, float, float], duration: float, setpoint: Setpoint) -> None:
    """Inside the thesis's 0.07 m box (+-0.035 m per axis) with speed < 0.04 m/s for the whole window."""
    def check(s: Sim) -> None:
        err = [abs(a - b) for a, b in zip(s.pos, target)]
        assert max(err) < 0.035, (s.t, err)
        assert s.speed < 0.04, (s.t, s.speed)

    sim.run(duration, setpoint, each_step=check)


# --------------------------------------------------------------------------- offboard flight

def test_offboard_position_steps_settle_in_the_thesis_box() -> None:
    sim = Sim()
    sim.offboard_takeoff(2.0, settle=7.0)
    sp = Setpoint(position=(0.0, 0.0, 2.0))
    sim.run(3.0, sp)
    assert_holds(sim, (0.0, 0.0, 2.0), 1.0, sp)

    sp = Setpoint(position=(-5.0, -2.0, 4.0))
    sim.run(9.0, sp)  # settles within ~9 s of the step
    assert_holds(sim, (-5.0, -2.0, 4.0), 1.0, sp)
    assert sim.fc.mode == "OFFBOARD" and sim.fc.armed
    assert sim.fc.landed_state == LandedState.IN_AIR


def test_position_with_yaw_setpoint_turns_to_the_heading() -> None:
    sim = Sim()
    sim.offboard_takeoff()
    sp = Setpoint(position=(1.0, 1.0, 2.5), yaw=2.5)
    sim.run(8.0, sp)
    assert sim.yaw == pytest.approx(2.5, abs=0.02)
    assert sim.pos == pytest.approx((1.0, 1.0, 2.5), abs=0.05)


def test_body_frame_velocity_moves_along_the_heading() -> None:
    sim = Sim()
    sim.offboard_takeoff()
    sim.run(4.0, Setpoint(position=(0.0, 0.0, 2.0), yaw=math.pi / 2.0))  # face north
    start = sim.pos
    sim.run(3.0, Setpoint(velocity=(1.0, 0.0, 0.0), yaw_rate=0.0, frame=SetpointFrame.BODY))
    dx, dy, dz = (a - b for a, b in zip(sim.pos, start))
    assert dy > 2.0  # forward = north
    assert abs(dx) < 0.15 and abs(dz) < 0.1
    assert sim.quad.velocity[1] == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("rate", [0.5, -0.5])
def test_yaw_rate_setpoint_turns_the_right_way(rate: float) -> None:
    sim = Sim()
    sim.offboard_takeoff()
    yaw0 = sim.yaw
    sp = Setpoint(velocity=(0.0, 0.0, 0.0), yaw_rate=rate, frame=SetpointFrame.BODY)
    sim.run(1.0, sp)
    yaw1 = sim.yaw
    sim.run(2.0, sp)
    # Positive = counter-clockwise seen from above (ENU yaw increases); steady rate after the spin-up.
    assert wrap_pi(sim.yaw - yaw1) == pytest.approx(2.0 * rate, abs=0.05)
    assert wrap_pi(yaw1 - yaw0) * rate > 0.0
    assert sim.quad.angular_velocity[2] == pytest.approx(rate, abs=0.02)


def test_yaw_rate_with_zero_velocity_holds_position() -> None:
    sim = Sim()
    sim.offboard_takeoff()
    start = sim.pos
    sim.run(3.0, Setpoint(velocity=(0.0, 0.0, 0.0), yaw_rate=0.8))
    assert sim.pos == pytest.approx(start, abs=0.08)
    assert sim.quad.angular_velocity[2] == pytest.approx(0.8, abs=0.03)


# --------------------------------------------------------------------------- failsafes, landing, disarm

def test_offboard_loss_holds_in_position_mode() -> None:
    """v1.16's default COM_OBL_RC_ACT 0 flies Position mode, sticks or not (failsafe.cpp checkModeFallback)."""
    sim = Sim()
    sim.offboard_takeoff()
    sim.fc.events.clear()
    t_last = sim.t
    assert sim.run(3.0, until=lambda s: s.fc.mode == "POSCTL")
    assert sim.t - t_last == pytest.approx(1.0, abs=0.05)  # COM_OF_LOSS_T
    assert any("offboard setpoints lost" in e and "POSCTL" in e for e in sim.fc.events)
    hold = sim.pos
    sim.run(3.0)
    assert sim.pos == pytest.approx(hold, abs=0.05)
    assert sim.fc.armed and sim.fc.intended_mode == "OFFBOARD"


def test_offboard_loss_lands_with_com_obl_rc_act_4_then_auto_disarms() -> None:
    sim = Sim()
    assert sim.fc.set_param("COM_OBL_RC_ACT", 4)[0]
    sim.offboard_takeoff(z=1.5)
    assert sim.run(2.0, until=lambda s: s.fc.mode == "AUTO.LAND")
    assert sim.fc.landed_state == LandedState.LANDING
    assert sim.run(5.0, until=lambda s: s.fc.landed_state == LandedState.ON_GROUND)
    t_landed = sim.t
    assert sim.fc.armed
    assert sim.run(3.0, until=lambda s: not s.fc.armed)
    assert sim.t - t_landed == pytest.approx(2.0, abs=0.05)  # COM_DISARM_LAND
    assert sim.pos[2] == pytest.approx(IRIS.rest_height, abs=1e-6)


def test_auto_land_descends_at_land_speed_and_disarms() -> None:
    sim = Sim()
    sim.offboard_takeoff(z=2.5)
    xy = sim.pos[:2]
    assert sim.fc.land(sim.t) == (True, "mode AUTO.LAND")
    sim.run(1.0)
    z0 = sim.pos[2]
    sim.run(1.0)
    assert sim.pos[2] - z0 == pytest.approx(-0.7, abs=0.07)  # MPC_LAND_SPEED below MPC_LAND_ALT2
    assert sim.run(6.0, until=lambda s: not s.fc.armed)
    assert sim.fc.landed_state == LandedState.ON_GROUND
    assert sim.pos[:2] == pytest.approx(xy, abs=0.05)
    assert sim.fc.mode == "OFFBOARD"  # disarmed, PX4 goes back to the last mode that allows arming
    assert sim.fc.thrust_setpoint == 0.0


def test_disarm_in_air_needs_force() -> None:
    sim = Sim()
    sim.offboard_takeoff()
    ok, reason = sim.fc.disarm(sim.t)
    assert not ok and "not landed" in reason
    assert sim.fc.armed
    assert sim.fc.disarm(sim.t, force=True) == (True, "disarmed")
    assert not sim.fc.armed
    cmd = sim.fc.update(sim.t, sim.quad.vehicle_state(), 0.0)
    assert cmd == (0.0, 0.0, 0.0, 0.0)
    assert sim.run(2.0, until=lambda s: s.fc.landed_state == LandedState.ON_GROUND)  # fell and was detected


def test_preflight_auto_disarm_when_not_taking_off() -> None:
    sim = Sim()
    assert sim.fc.set_param("COM_DISARM_PRFLT", 1.5)[0]
    sim.run(0.1)
    assert sim.fc.set_mode("AUTO.LOITER", sim.t)[0]
    assert sim.fc.arm(sim.t)[0]
    t_arm = sim.t
    assert sim.run(3.0, until=lambda s: not s.fc.armed)
    assert sim.t - t_arm == pytest.approx(1.5, abs=0.05)
    assert sim.pos[2] == pytest.approx(IRIS.rest_height)  # idle motors never lifted it


def test_rtl_climbs_returns_home_and_lands() -> None:
    sim = Sim()
    sim.offboard_takeoff()
    home = sim.fc.home
    assert home == pytest.approx((0.0, 0.0, IRIS.rest_height))
    sim.run(4.0, Setpoint(position=(6.0, -4.0, 2.0)))
    assert sim.fc.set_param("RTL_RETURN_ALT", 5.0)[0]  # SITL's 30 m would take a long test
    assert sim.fc.return_to_launch(sim.t) == (True, "mode AUTO.RTL")
    max_z: List[float] = [0.0]

    def track(s: Sim) -> None:
        max_z[0] = max(max_z[0], s.pos[2])

    assert sim.run(25.0, until=lambda s: not s.fc.armed, each_step=track)
    assert max_z[0] == pytest.approx(home[2] + 5.0, abs=0.15)  # RTL_RETURN_ALT above home
    assert sim.pos[:2] == pytest.approx(home[:2], abs=0.15)
    assert sim.fc.landed_state == LandedState.ON_GROUND
    assert (6, "RTL: land at destination\t") in sim.fc.texts_since(0)[1]


def test_auto_takeoff_reaches_mis_takeoff_alt_then_loiters() -> None:
    sim = Sim()
    sim.run(0.1)
    states: List[LandedState] = []

    def record(s: Sim) -> None:
        if not states or states[-1] != s.fc.landed_state:
            states.append(s.fc.landed_state)

    assert sim.fc.takeoff(sim.t)[0]
    assert not sim.fc.armed and sim.fc.mode == "AUTO.TAKEOFF"  # NAV_TAKEOFF changes the mode only
    assert sim.fc.arm(sim.t)[0]
    assert sim.run(8.0, until=lambda s: s.fc.mode == "AUTO.LOITER", each_step=record)
    sim.run(5.0, each_step=record)
    assert sim.pos[2] == pytest.approx(IRIS.rest_height + 2.5, abs=0.04)  # MIS_TAKEOFF_ALT above the vehicle
    assert states == [LandedState.ON_GROUND, LandedState.TAKEOFF, LandedState.IN_AIR]


def test_takeoff_altitude_argument_and_bad_values() -> None:
    sim = Sim()
    sim.run(0.1)
    assert not sim.fc.takeoff(sim.t, float("nan"))[0]
    assert not sim.fc.takeoff(sim.t, 2e4)[0]
    assert sim.fc.takeoff(sim.t, 1.2)[0] and sim.fc.arm(sim.t)[0]
    sim.run(8.0)
    assert sim.fc.mode == "AUTO.LOITER"
    assert sim.pos[2] == pytest.approx(1.2, abs=0.05)


def test_mission_visits_waypoints_in_order_and_lands() -> None:
    sim = Sim()
    sim.run(0.1)
    items = [
        MissionItem(0.0, 0.0, 3.0, MissionCommand.NAV_TAKEOFF),
        MissionItem(4.0, 0.0, 3.0, acceptance_radius=0.3),
        MissionItem(4.0, 4.0, 4.0, MissionCommand.NAV_LOITER_TIME, hold_time=1.0, acceptance_radius=0.3),
        MissionItem(0.0, 4.0, 3.0, acceptance_radius=0.3),
        MissionItem(0.0, 4.0, 0.0, MissionCommand.NAV_LAND),
    ]
    assert sim.fc.upload_mission(items)[0]
    assert sim.fc.mission_seq == 0
    assert sim.fc.set_mode("AUTO.MISSION", sim.t)[0]
    assert sim.fc.arm(sim.t)[0]
    reached: List[Tuple[int, Tuple[float, float, float]]] = []

    def record(s: Sim) -> None:
        if s.fc.mission_reached >= 0 and (not reached or reached[-1][0] != s.fc.mission_reached):
            reached.append((s.fc.mission_reached, s.pos))

    assert sim.run(40.0, until=lambda s: not s.fc.armed, each_step=record)
    assert [i for i, _ in reached] == [0, 1, 2, 3, 4]
    for i, p in reached[1:4]:
        assert math.hypot(p[0] - items[i].x, p[1] - items[i].y) < 0.3
        assert abs(p[2] - items[i].z) < 0.8
    assert sim.pos[:2] == pytest.approx((0.0, 4.0), abs=0.2)
    assert sim.fc.landed_state == LandedState.ON_GROUND
    assert sim.fc.mission_seq == 4


def test_mission_ending_with_rtl_returns_home() -> None:
    sim = Sim()
    sim.run(0.1)
    items = [MissionItem(3.0, 0.0, 2.0), MissionItem(0.0, 0.0, 0.0, MissionCommand.NAV_RETURN_TO_LAUNCH)]
    assert sim.fc.set_param("RTL_RETURN_ALT", 5.0)[0]
    assert sim.fc.upload_mission(items)[0]
    assert sim.fc.set_mode("AUTO.MISSION", sim.t)[0] and sim.fc.arm(sim.t)[0]
    assert sim.run(15.0, until=lambda s: s.fc.mode == "AUTO.RTL")
    assert sim.fc.mission_reached == 1
    assert sim.run(25.0, until=lambda s: not s.fc.armed)
    assert sim.pos[:2] == pytest.approx((0.0, 0.0), abs=0.15)


def test_mission_from_the_ground_inserts_takeoff_and_loiters_at_the_end() -> None:
    sim = Sim()
    sim.run(0.1)
    assert sim.fc.upload_mission([MissionItem(2.0, 1.0, 3.0)])[0]
    assert sim.fc.set_mode("AUTO.MISSION", sim.t)[0] and sim.fc.arm(sim.t)[0]
    assert sim.run(15.0, until=lambda s: s.fc.mission_reached == 0)
    sim.run(6.0)
    assert sim.fc.mode == "AUTO.MISSION" and sim.fc.armed
    assert sim.pos == pytest.approx((2.0, 1.0, 3.0), abs=0.05)


# --------------------------------------------------------------------------- PX4 rules

def test_offboard_needs_a_setpoint_within_com_of_loss_t() -> None:
    """PX4's offboard check: the newest setpoint is younger than COM_OF_LOSS_T; one setpoint is enough. Checked at
    arming and at a mode change in the air (a mode change while disarmed is always accepted)."""
    sim = Sim()
    sim.run(0.1)
    assert sim.fc.set_mode("OFFBOARD", sim.t)[0]
    ok, reason = sim.fc.arm(sim.t)
    assert not ok and "no offboard setpoint within COM_OF_LOSS_T" in reason
    sp = Setpoint(position=(0.0, 0.0, 2.0))
    sim.fc.set_setpoint(sp, sim.t)
    assert sim.fc.set_mode("offboard", sim.t)[0]  # mavros strings are case-insensitive
    assert sim.fc.arm(sim.t)[0]  # one setpoint is enough
    sim.run(2.0, sp)
    assert sim.fc.set_mode("AUTO.LOITER", sim.t)[0]
    sim.run(1.05)  # older than COM_OF_LOSS_T = 1 s now
    ok, reason = sim.fc.set_mode("OFFBOARD", sim.t)
    assert not ok and reason.temporary
    assert sim.fc.set_param("COM_OF_LOSS_T", 3.0)[0]
    assert sim.fc.set_mode("OFFBOARD", sim.t)[0]
    assert sim.fc.mode == FlightMode.OFFBOARD.value


def test_arm_refusals_say_why() -> None:
    sim = Sim()
    ok, reason = sim.fc.arm(0.0)
    assert not ok and reason == "no vehicle state yet"
    sim.run(0.1)
    assert sim.fc.set_mode("AUTO.LAND", sim.t)[0]
    ok, reason = sim.fc.arm(sim.t)
    assert not ok and reason == "mode AUTO.LAND is not suitable for arming" and reason.temporary

    # OFFBOARD selected while streaming, then the stream stops: arming needs it live.
    sp = Setpoint(position=(0.0, 0.0, 2.0))
    sim.run(0.3, sp)
    assert sim.fc.set_mode("OFFBOARD", sim.t)[0]
    sim.run(1.0)
    ok, reason = sim.fc.arm(sim.t)
    assert not ok and "no offboard setpoint within COM_OF_LOSS_T" in reason
    assert any("arming refused" in e for e in sim.fc.events)
    assert (2, "Arming denied: Resolve system health failures first\t") in sim.fc.texts_since(0)[1]

    # In the air (after a forced disarm) arming is refused unless forced.
    sim2 = Sim()
    sim2.offboard_takeoff()
    sim2.fc.disarm(sim2.t, force=True)
    sim2.run(0.05)
    ok, reason = sim2.fc.arm(sim2.t)
    assert not ok and reason == "not landed"
    assert sim2.fc.arm(sim2.t, force=True)[0]


def test_unknown_and_unsupported_modes_are_refused_with_reasons() -> None:
    fc = FlightController()
    ok, reason = fc.set_mode("WARP.SPEED", 0.0)
    assert not ok and "unknown mode" in reason and "AUTO.LOITER" in reason and "OFFBOARD" in reason
    for name in ("MANUAL", "STABILIZED", "ACRO"):
        ok, reason = fc.set_mode(name, 0.0)
        assert not ok and "not supported by this simulator" in reason
    assert fc.mode == "AUTO.LOITER"
    assert fc.landed_state == LandedState.UNDEFINED


def test_param_overrides_at_boot_and_reset_keep_params_and_mission() -> None:
    fc = FlightController(params={"MIS_TAKEOFF_ALT": 4.0, "COM_OBL_RC_ACT": 4})
    assert fc.get_param("MIS_TAKEOFF_ALT") == 4.0 and fc.get_param("COM_OBL_RC_ACT") == 4
    with pytest.raises(ValueError, match="COM_OBL_RC_ACT"):
        FlightController(params={"COM_OBL_RC_ACT": 2.5})
    with pytest.raises(ValueError, match="unknown parameter"):
        FlightController(params={"NO_SUCH_PARAM": 1})
    assert fc.param_is_int("COM_OBL_RC_ACT") and not fc.param_is_int("MIS_TAKEOFF_ALT")

    sim = Sim()
    sim.offboard_takeoff()
    assert sim.fc.last_setpoint_time is not None
    assert sim.fc.upload_mission([MissionItem(1.0, 0.0, 2.0)])[0]
    assert sim.fc.set_param("MPC_XY_CRUISE", 3.0)[0]
    sim.fc.reset(sim.t)
    assert not sim.fc.armed and sim.fc.mode == "AUTO.LOITER"
    assert sim.fc.last_setpoint_time is None and sim.fc.home is None
    assert sim.fc.landed_state == LandedState.UNDEFINED
    assert sim.fc.get_param("MPC_XY_CRUISE") == 3.0 and sim.fc.mission_seq == 0
    assert sim.run(3.0, until=lambda s: s.fc.landed_state == LandedState.ON_GROUND)  # fell, detected
    assert sim.fc.home is not None


def test_teleport_in_the_air_recaptures_the_hold_position() -> None:
    sim = Sim()
    sim.offboard_takeoff()
    sim.run(2.0, until=lambda s: s.fc.mode == "POSCTL")  # stream stopped: hold
    sim.quad.position = (3.0, -2.0, 4.0)
    sim.quad.velocity = (0.0, 0.0, 0.0)
    sim.fc.notify_teleport(sim.t, sim.quad.vehicle_state())
    sim.run(4.0)
    assert sim.fc.armed and sim.fc.landed_state == LandedState.IN_AIR
    assert sim.pos == pytest.approx((3.0, -2.0, 4.0), abs=0.05)


def test_mission_upload_validation() -> None:
    fc = FlightController()
    ok, reason = fc.upload_mission([MissionItem(0.0, 0.0, 2.0, command=183)])
    assert not ok and "183" in reason
    assert not fc.upload_mission([MissionItem(0.0, float("nan"), 2.0)])[0]
    assert not fc.upload_mission([(1.0, 2.0, 3.0)])[0]  # type: ignore[list-item]
    assert fc.upload_mission([MissionItem(1.0, 2.0, 3.0)]) == (True, "mission with 1 items")
    assert fc.mission_items[0].command == MissionCommand.NAV_WAYPOINT
    assert fc.mission_items[0].acceptance_radius == 0.0  # None -> 0.0 = NAV_ACC_RAD
    assert fc.clear_mission()[0] and fc.mission_seq == -1 and fc.mission_items == ()


# --------------------------------------------------------------------------- setpoints

def test_setpoint_validation_rejects_bad_values() -> None:
    bad = [
        Setpoint(position=(float("nan"), 0.0, 1.0)),
        Setpoint(velocity=(0.0, float("inf"), 0.0)),
        Setpoint(position=(2e4, 0.0, 1.0)),
        Setpoint(velocity=(60.0, 0.0, 0.0)),
        Setpoint(position=(1.0, None, 1.0)),
        Setpoint(velocity=(0.0, 0.0, 0.0), yaw=float("nan")),
        Setpoint(yaw=1.0),
        Setpoint(),
        Setpoint(position=(0.0, 0.0, 1.0), frame=3),  # type: ignore[arg-type]
    ]
    fc = FlightController()
    for sp in bad:
        with pytest.raises(SetpointError):
            validate_setpoint(sp)
        ok, reason = fc.set_setpoint(sp, 0.0)
        assert not ok and reason
    assert not fc.set_setpoint(None, 0.0)[0]  # type: ignore[arg-type]
    assert fc.last_setpoint is None
    # Positions are not clamped to any workspace.
    assert validate_setpoint(Setpoint(position=(9000.0, -500.0, 300.0))).position == (9000.0, -500.0, 300.0)


def test_setpoint_from_position_target_mask_and_frames() -> None:
    pos, vel, acc = (1.0, 2.0, 3.0), (0.5, -0.5, 0.2), (0.1, 0.0, 0.0)
    # Velocity + yaw rate (the thesis's body-frame commands): ignore position, accel, yaw.
    mask = 1 | 2 | 4 | 64 | 128 | 256 | 1024
    sp = setpoint_from_position_target(mask, 8, pos, vel, acc, 0.3, 0.4)
    assert sp.frame is SetpointFrame.BODY
    assert sp.position is None and sp.acceleration is None and sp.yaw is None
    assert sp.velocity == (0.5, -0.5, 0.2) and sp.yaw_rate == pytest.approx(0.4)
    # Position + yaw in the local frame; the ignored fields may hold garbage.
    mask = 8 | 16 | 32 | 64 | 128 | 256 | 2048
    sp = setpoint_from_position_target(mask, 1, pos, (float("nan"),) * 3, acc, 1.0, float("nan"))
    assert sp.frame is SetpointFrame.LOCAL and sp.position == pos and sp.velocity is None
    assert sp.yaw == pytest.approx(1.0) and sp.yaw_rate is None
    # Altitude hold with horizontal velocity.
    sp = setpoint_from_position_target(1 | 2 | 32 | 64 | 128 | 256 | 1024 | 2048, 1, pos, vel, acc, 0.0, 0.0)
    assert sp.position == (None, None, 3.0) and sp.velocity == (0.5, -0.5, None)

    with pytest.raises(SetpointError, match="coordinate frame 5 unsupported"):
        setpoint_from_position_target(0, 5, pos, vel, acc, 0.0, 0.0)
    with pytest.raises(SetpointError, match="no position, velocity or acceleration"):
        setpoint_from_position_target(0xFFF & ~512, 1, pos, vel, acc, 0.0, 0.0)
    with pytest.raises(SetpointError, match="FORCE"):
        setpoint_from_position_target(512, 1, pos, vel, acc, 0.0, 0.0)
    with pytest.raises(SetpointError):
        setpoint_from_position_target(0, 1, (float("nan"), 0.0, 0.0), vel, acc, 0.0, 0.0)
    assert isinstance(SetpointError("x"), ValueError)


# --------------------------------------------------------------------------- parameters

def test_params_have_px4_defaults_and_checked_setters() -> None:
    fc = FlightController()
    defaults = {"MIS_TAKEOFF_ALT": 2.5, "COM_OF_LOSS_T": 1.0, "COM_OBL_RC_ACT": 0, "RTL_RETURN_ALT": 30.0,
                "COM_DISARM_LAND": 2.0, "COM_DISARM_PRFLT": 10.0, "MAV_TYPE": 2, "SYS_AUTOSTART": 10015}
    for name, value in defaults.items():
        assert fc.get_param(name) == value
        assert type(fc.get_param(name)) is type(value)
    for name in ("MPC_XY_VEL_MAX", "MPC_XY_CRUISE", "MPC_Z_VEL_MAX_UP", "MPC_Z_VEL_MAX_DN", "MPC_TILTMAX_AIR",
                 "MPC_LAND_SPEED", "MPC_TKO_SPEED", "NAV_ACC_RAD"):
        assert name in fc.param_names() and not fc.param_spec(name).is_int
    assert fc.param_spec("COM_OBL_RC_ACT").is_int

    assert fc.set_param("MIS_TAKEOFF_ALT", 3) == (True, "MIS_TAKEOFF_ALT set to 3.0")  # int into a float param
    assert fc.get_param("MIS_TAKEOFF_ALT") == 3.0
    assert fc.set_param("COM_OBL_RC_ACT", 4.0)[0] and fc.get_param("COM_OBL_RC_ACT") == 4
    ok, reason = fc.set_param("COM_OBL_RC_ACT", 4.5)
    assert not ok and "integer" in reason
    ok, reason = fc.set_param("MPC_XY_CRUISE", 2.0)  # PX4's range is [3, 20]
    assert not ok and "out of range [3, 20]" in reason
    ok, reason = fc.set_param("MPC_TILTMAX_AIR", 95.0)
    assert not ok and "out of range" in reason
    assert not fc.set_param("MPC_XY_VEL_MAX", float("nan"))[0]
    assert not fc.set_param("MPC_XY_VEL_MAX", "fast")[0]  # type: ignore[arg-type]
    assert not fc.set_param("MPC_XY_VEL_MAX", True)[0]
    assert not fc.set_param("MAV_TYPE", 1)[0]
    ok, reason = fc.set_param("NO_SUCH_PARAM", 1)
    assert not ok and "unknown parameter" in reason
    with pytest.raises(KeyError):
        fc.get_param("NO_SUCH_PARAM")
    assert fc.get_param("MPC_TILTMAX_AIR") == 45.0


def test_xy_velocity_limit_param_is_honoured() -> None:
    sim = Sim()
    assert sim.fc.set_param("MPC_XY_VEL_MAX", 2.0)[0]
    sim.offboard_takeoff()
    top: List[float] = [0.0]

    def track(s: Sim) -> None:
        top[0] = max(top[0], math.hypot(s.quad.velocity[0], s.quad.velocity[1]))

    sim.run(5.0, Setpoint(position=(20.0, 0.0, 2.0)), each_step=track)
    assert 1.9 < top[0] < 2.15


# --------------------------------------------------------------------------- attitude / rate offboard

def _att(roll: float, pitch: float, yaw: float, thrust: float) -> AttitudeSetpoint:
    q = quat_from_euler(roll, pitch, yaw)
    return attitude_setpoint_from_target(7, q, (0.0, 0.0, 0.0), thrust)  # mask 7: ignore the body rates


def _run_attitude(sim: Sim, sp: AttitudeSetpoint, duration: float, until=None) -> bool:
    def feed(s: Sim) -> None:
        if s.step_count % 12 == 0:  # 20 Hz
            assert s.fc.set_attitude_setpoint(sp, s.t)[0]
    return sim.run(duration, until=until, each_step=feed)


def test_thrust_at_mpc_thr_hover_hovers_and_more_climbs() -> None:
    sim = Sim()
    sim.run(0.1)
    hover = sim.fc.get_param("MPC_THR_HOVER")
    assert sim.fc.set_attitude_setpoint(_att(0, 0, 0, hover + 0.2), sim.t)[0]
    assert sim.fc.set_mode("OFFBOARD", sim.t)[0]  # one attitude setpoint is an offboard stream as well
    assert sim.fc.arm(sim.t)[0]
    assert _run_attitude(sim, _att(0, 0, 0, hover + 0.2), 10.0, until=lambda s: s.pos[2] > 3.0)
    assert sim.fc.landed_state == LandedState.IN_AIR
    vz0 = sim.quad.velocity[2]
    _run_attitude(sim, _att(0, 0, 0, hover), 2.0)
    accel = (sim.quad.velocity[2] - vz0) / 2.0  # only the (small) drag slows the climb
    assert -0.6 < accel < 0.0, f"MPC_THR_HOVER should balance the weight; vertical acceleration {accel:.2f} m/s^2"


def test_attitude_offboard_climbs_and_crosses_a_boundary() -> None:
    """PX4's attctl integration test in miniature: a tilted attitude and 0.7 thrust carry the vehicle away."""
    sim = Sim()
    sim.run(0.1)
    sp = _att(-0.25, 0.15, 0.0, 0.7)  # roll left, pitch nose down (FLU): flies +x and +y
    assert sim.fc.set_attitude_setpoint(sp, sim.t)[0]
    assert sim.fc.set_mode("OFFBOARD", sim.t)[0] and sim.fc.arm(sim.t)[0]
    crossed = _run_attitude(sim, sp, 20.0, until=lambda s: s.pos[0] > 20 and s.pos[1] > 10 and s.pos[2] > 10)
    assert crossed, (sim.t, sim.pos)
    assert sim.fc.mode == "OFFBOARD" and sim.fc.armed


def test_body_rate_offboard_turns_at_the_commanded_rate() -> None:
    sim = Sim()
    sim.offboard_takeoff(z=3.0)
    hover = sim.fc.get_param("MPC_THR_HOVER")
    sp = attitude_setpoint_from_target(128, (0, 0, 0, 0), (0.0, 0.0, 0.6), hover)  # rates only: yaw 0.6 rad/s
    _run_attitude(sim, sp, 2.0)
    assert sim.quad.angular_velocity[2] == pytest.approx(0.6, abs=0.05)
    assert sim.fc.mode == "OFFBOARD"
    sim.fc.set_setpoint(Setpoint(position=(0.0, 0.0, 3.0)), sim.t)  # back to position control
    sim.run(6.0, Setpoint(position=(0.0, 0.0, 3.0)))
    assert sim.pos == pytest.approx((0.0, 0.0, 3.0), abs=0.15)


@pytest.mark.parametrize("mask, q, thrust, why", [
    (7, (0.0, 0.0, 0.0, 0.0), 0.5, "zero quaternion"),
    (7, (float("nan"), 0.0, 0.0, 1.0), 0.5, "NaN"),
    (7, (0.0, 0.0, 0.0, 1.0), 1.2, "within 0..1"),
    (7, (0.0, 0.0, 0.0, 1.0), -0.1, "within 0..1"),
    (7, (0.0, 0.0, 0.0, 1.0), float("inf"), "within 0..1"),
    (128 | 1 | 2, (0.0, 0.0, 0.0, 1.0), 0.5, "ignores both"),
])
def test_bad_attitude_setpoints_are_refused(mask: int, q, thrust: float, why: str) -> None:
    with pytest.raises(SetpointError, match=why):
        attitude_setpoint_from_target(mask, q, (0.0, 0.0, 0.0), thrust)


# --------------------------------------------------------------------------- failsafe actions, manual control

@pytest.mark.parametrize("act, mode, armed", [(0, "POSCTL", True), (1, "ALTCTL", True), (2, "AUTO.LOITER", True),
                                              (3, "AUTO.RTL", True), (4, "AUTO.LAND", True), (5, "AUTO.LOITER", True),
                                              (6, "OFFBOARD", False), (7, "OFFBOARD", False)])
def test_offboard_loss_action_follows_com_obl_rc_act(act: int, mode: str, armed: bool) -> None:
    sim = Sim()
    assert sim.fc.set_param("COM_OBL_RC_ACT", act)[0]
    sim.offboard_takeoff(z=2.0)
    assert sim.run(2.0, until=lambda s: s.fc.mode != "OFFBOARD" or not s.fc.armed)
    sim.run(0.1)
    assert (sim.fc.mode, sim.fc.armed) == (mode, armed), list(sim.fc.events)[-3:]


def _sticks(sim: Sim, x: float, y: float, z: float, r: float, duration: float, until=None) -> bool:
    def feed(s: Sim) -> None:
        if s.step_count % 12 == 0:
            assert s.fc.set_manual_control(x, y, z, r, s.t)[0]
    return sim.run(duration, until=until, each_step=feed)


def test_posctl_sticks_fly_along_the_heading_and_release_holds() -> None:
    sim = Sim(yaw=math.pi / 2)  # facing north
    sim.run(0.1)
    assert sim.fc.set_mode("POSCTL", sim.t)[0]
    assert not sim.fc.arm(sim.t)[0]  # POSCTL needs manual control to arm
    _sticks(sim, 0, 0, 0.5, 0, 0.1)
    assert sim.fc.arm(sim.t)[0]
    assert _sticks(sim, 0, 0, 1.0, 0, 10.0, until=lambda s: s.pos[2] > 3.0)  # full throttle: climb
    _sticks(sim, 0, 0, 0.5, 0, 2.0)
    z_hold = sim.pos[2]
    _sticks(sim, 0.5, 0, 0.5, 0, 3.0)  # half forward: north at half MPC_VEL_MANUAL
    assert sim.quad.velocity[1] > 4.0 and abs(sim.quad.velocity[0]) < 0.5
    _sticks(sim, 0, 0, 0.5, 0, 10.0)  # released: brake and hold
    hold = sim.pos
    _sticks(sim, 0, 0, 0.5, 0, 3.0)
    assert sim.pos == pytest.approx(hold, abs=0.05) and sim.pos[2] == pytest.approx(z_hold, abs=0.3)
    _sticks(sim, 0, 0, 0.5, 0.5, 2.0)  # yaw stick right: clockwise
    assert sim.quad.angular_velocity[2] < -0.5


def test_manual_control_loss_triggers_nav_rcl_act() -> None:
    sim = Sim()
    assert sim.fc.set_param("NAV_RCL_ACT", 3)[0]  # Land
    sim.run(0.1)
    assert sim.fc.set_mode("ALTCTL", sim.t)[0]
    _sticks(sim, 0, 0, 0.5, 0, 0.1)
    assert sim.fc.arm(sim.t)[0]
    assert _sticks(sim, 0, 0, 1.0, 0, 10.0, until=lambda s: s.pos[2] > 2.0)
    _sticks(sim, 0.5, 0, 0.5, 0, 1.0)  # ALTCTL: the stick tilts, the vehicle accelerates forward
    assert sim.quad.velocity[0] > 1.0
    t_last = sim.t
    assert sim.run(2.0, until=lambda s: s.fc.mode == "AUTO.LOITER")  # Hold first ...
    assert sim.t - t_last == pytest.approx(0.5, abs=0.05)  # COM_RC_LOSS_T
    assert sim.run(7.0, until=lambda s: s.fc.mode == "AUTO.LAND")  # ... for COM_FAIL_ACT_T, then Land
    assert sim.t - t_last == pytest.approx(5.5, abs=0.05)
    assert any("manual control lost, NAV_RCL_ACT=3" in e for e in sim.fc.events)


# --------------------------------------------------------------------------- reposition, speed, missions

def test_reposition_flies_to_the_point_in_hold_at_the_commanded_speed() -> None:
    sim = Sim()
    assert not sim.fc.reposition((5.0, 5.0, 4.0), None, sim.t)[0]  # on the ground: refused
    sim.offboard_takeoff(z=3.0)
    assert sim.fc.reposition((20.0, 0.0, None), math.pi / 2, sim.t)[0]
    assert sim.fc.set_cruise_speed(2.0, sim.t)[0]
    top = [0.0]
    sim.run(20.0, each_step=lambda s: top.__setitem__(0, max(top[0], math.hypot(*s.quad.velocity[:2]))))
    assert sim.fc.mode == "AUTO.LOITER"
    assert sim.pos == pytest.approx((20.0, 0.0, 3.0), abs=0.15) and sim.yaw == pytest.approx(math.pi / 2, abs=0.03)
    assert 1.8 < top[0] < 2.2, top[0]


def test_mission_do_items_speed_jump_delay_home_and_camera() -> None:
    C = MissionCommand
    items = [
        MissionItem(0.0, 0.0, 3.0, C.NAV_TAKEOFF),
        MissionItem(0, 0, 0, C.DO_CHANGE_SPEED, params=(1.0, 2.0, -1.0, 0.0)),
        MissionItem(0, 0, 0, C.DO_SET_CAM_TRIGG_DIST, params=(2.0, 0.0, 1.0, 0.0)),
        MissionItem(8.0, 0.0, 3.0, acceptance_radius=0.3),
        MissionItem(0, 0, 0, C.NAV_DELAY, hold_time=1.5, params=(1.5, 0, 0, 0)),
        MissionItem(0.0, 0.0, 3.0, acceptance_radius=0.3),
        MissionItem(0, 0, 0, C.DO_JUMP, params=(3.0, 1.0, 0.0, 0.0)),  # fly 3..5 once more
        MissionItem(0, 0, 0, C.DO_SET_CAM_TRIGG_DIST, params=(0.0, 0.0, 0.0, 0.0)),
        MissionItem(0, 0, 0, C.DO_SET_ROI_NONE),
        MissionItem(0, 0, 0, C.DO_SET_HOME, params=(1.0, 0, 0, 0)),
        MissionItem(0.0, 0.0, 0.0, C.NAV_LAND),
    ]
    sim = Sim()
    sim.run(0.1)
    assert sim.fc.upload_mission(items)[0]
    assert sim.fc.set_mode("AUTO.MISSION", sim.t)[0] and sim.fc.arm(sim.t)[0]
    top = [0.0]

    def watch(s: Sim) -> None:
        if s.pos[2] > 2.5:
            top[0] = max(top[0], math.hypot(*s.quad.velocity[:2]))

    assert sim.run(120.0, each_step=watch, until=lambda s: s.fc.landed_state == LandedState.ON_GROUND
                   and s.fc.mission_reached == len(items) - 1 and s.t > 10)
    reached = sim.fc.reached_since(0)[1]  # every item, also the DO items reached in the same step
    assert reached == [0, 1, 2, 3, 4, 5, 6, 3, 4, 5, 6, 7, 8, 9, 10], reached
    assert 1.8 < top[0] < 2.2, f"DO_CHANGE_SPEED 2 m/s, flew {top[0]:.2f}"
    images = list(sim.fc.camera_images)
    assert 14 <= len(images) <= 18, len(images)  # ~32 m at 2 m spacing, plus the first shot
    assert any("NAV_DELAY" in e or "delay 1.5 s" in e for e in sim.fc.events)
    assert any("DO_SET_ROI_NONE accepted, no effect" in e for e in sim.fc.events)
