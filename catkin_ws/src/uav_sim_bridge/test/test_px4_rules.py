"""PX4 v1.16.0's commander, failsafe, receiver and navigator rules, one test per rule (docs/px4_compatibility.md).

Closed loop against the reference plant (test_flight_controller.Sim), no ROS. Each docstring names the PX4 source
file whose behaviour the test shows.
"""
from __future__ import annotations

import math
import threading
import time
from typing import List

import pytest

from test_flight_controller import Sim
from uav_sim_bridge import pacing
from uav_sim_bridge.fcu import commands, modes
from uav_sim_bridge.fcu.failsafe import Action, Conditions, Failsafe, mode_fallback
from uav_sim_bridge.fcu.modes import FlightMode, LandedState
from uav_sim_bridge.fcu.setpoints import Setpoint, SetpointError, SetpointFrame, setpoint_from_position_target
from uav_sim_bridge.vehicle import IRIS

CRITICAL, WARNING, INFO = 2, 4, 6
HOVER = Setpoint(position=(0.0, 0.0, 2.0))
TUTORIAL_MASK = 8 | 16 | 32 | 64 | 128 | 256 | 512 | 2048  # position + yaw, IGNORE_AFZ | FORCE | IGNORE_YAW_RATE


class FakeWall:
    """A wall clock the test moves: the loss clock of a run at rtf 0."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def texts(sim: Sim) -> List[str]:
    return [text for _, text in sim.fc.texts_since(0)[1]]


def sticks(sim: Sim, duration: float, x: float = 0.0, z: float = 0.5) -> None:
    """A GCS joystick (MANUAL_CONTROL) at 20 Hz for ``duration`` s."""
    sim.run(duration, each_step=lambda s: s.step_count % 12 == 0 and s.fc.set_manual_control(x, 0, z, 0, s.t))


def takeoff_with_sticks(sim: Sim, z: float = 2.0) -> None:
    """Offboard takeoff with a GCS joystick connected throughout (its sticks centred); it stops after."""
    def feed(s: Sim) -> None:
        if s.step_count % 12 == 0:
            s.fc.set_manual_control(0, 0, 0.5, 0, s.t)
            s.fc.set_setpoint(Setpoint(position=(0.0, 0.0, z)), s.t)
    sim.run(0.2, each_step=feed)
    assert sim.fc.set_mode("OFFBOARD", sim.t)[0] and sim.fc.arm(sim.t)[0]
    sim.run(6.0, each_step=feed)
    assert sim.pos[2] == pytest.approx(z, abs=0.1)


def streamed(sim: Sim, duration: float, sp: Setpoint = HOVER, rate_hz: float = 20.0, until=None) -> bool:
    every = max(1, int(round(240.0 / rate_hz)))
    return sim.run(duration, until=until,
                   each_step=lambda s: s.step_count % every == 0 and s.fc.set_setpoint(sp, s.t))


# --- 1. loss timeouts at any speed --------------------------------------------------------------------------

def test_loss_timing_follows_rcs_speed_factor_and_runs_on_the_wall_clock_at_rtf_0() -> None:
    """ROMFS/px4fmu_common/init.d-posix/rcS (PX4_SIM_SPEED_FACTOR block): a fixed factor scales the timeouts; rtf 0
    has none, so they run on the wall clock; lockstep keeps simulated time; rtf 1 scales only when the environment
    sets PX4_SIM_SPEED_FACTOR, as PX4's launch files leave it unset."""
    assert pacing.loss_timing(5.0, False) == pacing.LossTiming(False, 5.0)
    assert pacing.loss_timing(0.0, False) == pacing.LossTiming(True, None)
    assert pacing.loss_timing(2000.0, False) == pacing.LossTiming(True, None)
    assert pacing.loss_timing(0.0, True) == pacing.LossTiming(False, None)
    assert pacing.loss_timing(5.0, True) == pacing.LossTiming(False, None)
    assert pacing.loss_timing(1.0, False) == pacing.LossTiming(False, None)
    assert pacing.loss_timing(1.0, False, "1") == pacing.LossTiming(False, 1.0)


def test_a_stream_paced_on_the_wall_clock_keeps_offboard_at_13x_with_the_wall_loss_clock() -> None:
    """At rtf 0 (about 13x here) 5 Hz of wall time (a slow but legal offboard stream) is 0.4 Hz of simulated time:
    in simulated time the COM_OF_LOSS_T of 1 s is missed between setpoints; on the wall clock it is what it is."""
    def fly(wall_clock: bool) -> str:
        sim = Sim()
        wall = FakeWall()
        if wall_clock:
            sim.fc.set_link_clock(wall)
        sim.offboard_takeoff()
        sim.fc.events.clear()
        # 13x: each sim step (1/240 s) is 1/(240*13) s of wall; a setpoint every 1/5 s of wall = every 2.6 s sim
        every = int(round(240.0 * 13 / 5.0))

        def step(s: Sim) -> None:
            wall.now += 1.0 / (240.0 * 13)
            if s.step_count % every == 0:
                s.fc.set_setpoint(Setpoint(position=(3.0, 0.0, 2.0)), s.t)
        sim.run(6.0, each_step=step)
        return sim.fc.mode
    assert fly(wall_clock=True) == "OFFBOARD"
    assert fly(wall_clock=False) == "POSCTL"  # the same stream in simulated time: lost between setpoints


def test_the_stepping_loop_lets_a_waiting_thread_take_its_lock() -> None:
    """A loop that re-takes its lock at once (rtf 0) starves CPython's unfair lock; YieldingLock lets the
    setpoint and service threads in between steps."""
    lock = pacing.YieldingLock()
    cond = threading.Condition(lock)  # the lockstep gate waits on it
    got: List[float] = []
    stop = threading.Event()

    def loop() -> None:
        while not stop.is_set():
            with lock:
                x = 0
                for i in range(2000):  # a physics step's worth of holding it
                    x += i
            lock.yield_to_waiters()

    t = threading.Thread(target=loop)
    t.start()
    try:
        for _ in range(20):
            t0 = time.monotonic()
            with lock:
                got.append(time.monotonic() - t0)
            time.sleep(0.001)
        with cond:
            assert not cond.wait(0.01)  # a Condition over it still works (waits, times out, re-acquires)
    finally:
        stop.set()
        t.join(5.0)
    assert len(got) == 20 and max(got) < 0.5, got
    assert lock.waiting == 0 and not lock.yield_to_waiters()


# --- 2. offboard loss does not latch ------------------------------------------------------------------------

@pytest.mark.parametrize("with_sticks", [False, True])
def test_offboard_loss_flies_position_mode_and_offboard_returns_when_setpoints_resume(with_sticks: bool) -> None:
    """failsafe.cpp checkModeFallback + framework.cpp: the offboard-loss fallback (COM_OBL_RC_ACT 0: Position, v1.16
    with or without manual control) clears when its condition does; the intended mode stays OFFBOARD, so the vehicle
    flies OFFBOARD again by itself. HEARTBEAT MAV_STATE_CRITICAL meanwhile, "Failsafe activated" once."""
    sim = Sim()
    if with_sticks:
        assert sim.fc.set_param("COM_RCL_EXCEPT", 4)[0]  # the joystick stops: not a failsafe in OFFBOARD
        takeoff_with_sticks(sim)
    else:
        sim.offboard_takeoff()
    assert sim.run(2.0, until=lambda s: s.fc.mode == "POSCTL")
    assert sim.fc.intended_mode == "OFFBOARD" and sim.fc.failsafe_active
    assert sim.fc.heartbeat(sim.t)[2] == modes.MAV_STATE_CRITICAL
    sim.run(2.0)
    assert sim.fc.mode == "POSCTL"
    assert streamed(sim, 1.0, Setpoint(position=(2.0, 0.0, 2.0)), until=lambda s: s.fc.mode == "OFFBOARD")
    assert not sim.fc.failsafe_active and sim.fc.heartbeat(sim.t)[2] == modes.MAV_STATE_ACTIVE
    streamed(sim, 6.0, Setpoint(position=(2.0, 0.0, 2.0)))
    assert sim.pos == pytest.approx((2.0, 0.0, 2.0), abs=0.1)
    assert texts(sim).count("Failsafe activated\t") == 1


def test_a_mode_change_during_the_offboard_fallback_is_kept() -> None:
    """UserModeIntention.cpp: a commanded mode replaces the intention; the fallback (for OFFBOARD only) is gone."""
    sim = Sim()
    sim.offboard_takeoff()
    assert sim.run(2.0, until=lambda s: s.fc.mode == "POSCTL")
    assert sim.fc.set_mode("AUTO.LOITER", sim.t)[0]
    streamed(sim, 2.0)
    assert sim.fc.mode == "AUTO.LOITER" and not sim.fc.failsafe_active


# --- 3. type_mask FORCE ---------------------------------------------------------------------------------------

def test_force_is_refused_only_with_an_acceleration() -> None:
    """mavlink_receiver.cpp handle_message_set_position_target_local_ned: FORCE with an acceleration in use is
    refused ("force not supported"), otherwise ignored; the tutorials' position mask flies."""
    sp = setpoint_from_position_target(TUTORIAL_MASK, 1, (1.0, 2.0, 3.0), (0, 0, 0), (0, 0, 0), 0.0, 0.0)
    assert sp.position == (1.0, 2.0, 3.0) and sp.acceleration is None
    with pytest.raises(SetpointError) as err:
        setpoint_from_position_target(512 | 1 | 2 | 4 | 8 | 16 | 32, 1, (0, 0, 0), (0, 0, 0), (0.0, 0.0, 1.0), 0, 0)
    assert err.value.px4_text == "SET_POSITION_TARGET_LOCAL_NED force not supported\t"
    sim = Sim()
    sim.run(0.1)
    tutorial = setpoint_from_position_target(TUTORIAL_MASK, 1, (0.0, 0.0, 2.0), (0, 0, 0), (0, 0, 0), 0.0, 0.0)
    streamed(sim, 0.2, tutorial)
    assert sim.fc.set_mode("OFFBOARD", sim.t)[0] and sim.fc.arm(sim.t)[0]
    streamed(sim, 6.0, tutorial)
    assert sim.fc.mode == "OFFBOARD" and sim.pos[2] == pytest.approx(2.0, abs=0.1)


def test_each_refused_setpoint_message_gets_pxs_statustext() -> None:
    """mavlink_receiver.cpp: one STATUSTEXT per refused message, no throttle; the FCU queues eight as PX4's
    mavlink_log queue does, so a consumer that falls behind loses the oldest."""
    sim = Sim()
    for i in range(3):
        sim.fc.setpoint_refused(sim.t, "SET_POSITION_TARGET_LOCAL_NED coordinate frame 9 unsupported\t")
    cursor, got = sim.fc.texts_since(0)
    assert got == [(CRITICAL, "SET_POSITION_TARGET_LOCAL_NED coordinate frame 9 unsupported\t")] * 3
    for i in range(20):
        sim.fc.setpoint_refused(sim.t, f"text {i}\t")
    _, later = sim.fc.texts_since(cursor)
    assert [t for _, t in later] == [f"text {i}\t" for i in range(12, 20)]
    assert not any("text" in e for e in sim.fc.events)  # the receiver logs them throttled, not the event log


# --- 4. mode changes while disarmed ---------------------------------------------------------------------------

@pytest.mark.parametrize("mode, why", [("OFFBOARD", "no offboard setpoint"), ("AUTO.MISSION", "no mission"),
                                       ("AUTO.RTL", "not suitable for arming"), ("POSCTL", "no manual control")])
def test_a_mode_change_while_disarmed_is_always_accepted_and_arming_says_why_not(mode: str, why: str) -> None:
    """UserModeIntention.cpp change(): always allowed while disarmed; Commander.cpp arm(): the health and arming
    checks refuse arming, TEMPORARILY_REJECTED with "Arming denied: Resolve system health failures first"."""
    sim = Sim()
    sim.run(0.1)
    assert sim.fc.set_mode(mode, sim.t) == (True, f"mode {mode}")
    assert sim.fc.mode == mode and sim.fc.heartbeat(sim.t)[2] == modes.MAV_STATE_UNINIT  # would not arm
    ok, reason = sim.fc.arm(sim.t)
    assert not ok and why in reason and reason.temporary
    assert commands.result_of(ok, reason) == commands.MAV_RESULT_TEMPORARILY_REJECTED
    assert texts(sim)[-1] == "Arming denied: Resolve system health failures first\t"
    assert sim.fc.set_mode("AUTO.LOITER", sim.t)[0] and sim.fc.heartbeat(sim.t)[2] == modes.MAV_STATE_STANDBY


def test_in_the_air_a_mode_that_cannot_run_is_temporarily_rejected_with_pxs_text() -> None:
    """Commander.cpp DO_SET_MODE: refused -> TEMPORARILY_REJECTED and "Switching to <mode> is currently not
    available" (printRejectMode, at most once a second)."""
    sim = Sim()
    sim.offboard_takeoff()
    streamed(sim, 0.5)
    assert sim.fc.set_mode("AUTO.LOITER", sim.t)[0]
    for mode, name in (("AUTO.MISSION", "Mission"), ("POSCTL", "Position")):
        sim.run(1.1)
        ok, reason = sim.fc.set_mode(mode, sim.t)
        assert not ok and reason.temporary and sim.fc.mode == "AUTO.LOITER"
        assert texts(sim)[-1] == f"Switching to {name} is currently not available\t"
    assert commands.execute_command_long(_SimView(sim), commands.MAV_CMD_DO_SET_MODE,
                                         (1, modes.MAIN_POSCTL, 0)) [0] == commands.MAV_RESULT_TEMPORARILY_REJECTED


class _SimView:
    """What fcu.commands needs of a simulator (its FCU and clock)."""

    def __init__(self, sim: Sim) -> None:
        self.fc, self.time, self.origin_geodetic = sim.fc, sim.t, (47.0, 8.0, 488.0)


# --- 5. POSCTL / ALTCTL need manual control -------------------------------------------------------------------

@pytest.mark.parametrize("mode", ["POSCTL", "ALTCTL"])
def test_stick_modes_need_manual_control_to_arm(mode: str) -> None:
    """HealthAndArmingChecks/checks/modeCheck.cpp: without manual control the stick modes can neither be armed nor
    switched into in flight (mode_requirements.cpp mode_req_manual_control)."""
    sim = Sim()
    sim.run(0.1)
    assert sim.fc.set_mode(mode, sim.t)[0]
    ok, reason = sim.fc.arm(sim.t)
    assert not ok and "no manual control" in reason
    sticks(sim, 0.2)
    assert sim.fc.arm(sim.t)[0] and sim.fc.armed


def test_a_joystick_seen_while_disarmed_selects_position_mode() -> None:
    """Commander.cpp (manual control while disarmed, no mode change yet): PX4 switches to POSCTL."""
    sim = Sim()
    sim.run(0.1)
    sticks(sim, 0.2)
    assert sim.fc.mode == "POSCTL"
    sim2 = Sim()
    sim2.run(0.1)
    assert sim2.fc.set_mode("AUTO.LOITER", sim2.t)[0]
    sticks(sim2, 0.2)
    assert sim2.fc.mode == "AUTO.LOITER"  # a mode was asked for: kept


# --- 6. takeoff ---------------------------------------------------------------------------------------------------

def test_takeoff_changes_the_mode_only_and_never_descends() -> None:
    """Commander.cpp VEHICLE_CMD_NAV_TAKEOFF: a mode change (arming is separate); navigator/takeoff.cpp: NaN ->
    MIS_TAKEOFF_ALT above the vehicle ("Using default takeoff altitude"), a target below the vehicle -> where it is
    ("Already higher than takeoff altitude"), so 0 m AMSL (mavros CommandTOL's default) does not climb."""
    sim = Sim()
    sim.run(0.1)
    assert sim.fc.takeoff(sim.t)[0] and not sim.fc.armed and sim.fc.mode == "AUTO.TAKEOFF"
    sim.run(0.1)
    assert texts(sim)[-1] == "Using default takeoff altitude: 2.5 m\t"
    view = _SimView(sim)
    assert commands.takeoff_altitude(view, math.nan) is None
    assert commands.takeoff_altitude(view, 0.0) == -488.0  # 0 m AMSL in the map frame: far below
    assert sim.fc.takeoff(sim.t, commands.takeoff_altitude(view, 0.0))[0] and sim.fc.arm(sim.t)[0]
    sim.run(3.0)
    assert texts(sim)[-1] == "Already higher than takeoff altitude\t"
    assert sim.pos[2] == pytest.approx(IRIS.rest_height, abs=0.02)  # it did not climb
    assert sim.run(12.0, until=lambda s: not s.fc.armed)  # nothing to do: COM_DISARM_PRFLT disarms it


# --- 7. manual-control loss in every mode ------------------------------------------------------------------------

@pytest.mark.parametrize("mode", ["OFFBOARD", "AUTO.LOITER", "AUTO.MISSION"])
def test_manual_control_loss_acts_in_every_mode_after_holding_com_fail_act_t(mode: str) -> None:
    """failsafe.cpp checkStateAndMode: NAV_RCL_ACT (default 2 Return) in every mode COM_RCL_EXCEPT does not except;
    framework.cpp: a link-loss RTL holds COM_FAIL_ACT_T (5 s) first ("Failsafe activated: entering Hold for 5
    seconds"), then returns; the action stays after the sticks come back, until a mode change."""
    sim = Sim()
    takeoff_with_sticks(sim)
    if mode == "AUTO.MISSION":
        from uav_sim_bridge.fcu.mission import MissionItem
        assert sim.fc.upload_mission([MissionItem(0.0, 0.0, 2.0), MissionItem(0.0, 5.0, 2.0)])[0]
    assert sim.fc.set_mode(mode, sim.t)[0]
    t_last = sim.t  # the joystick was last heard at the end of the takeoff
    assert streamed(sim, 3.0, until=lambda s: s.fc.failsafe_active)
    assert sim.fc.mode == "AUTO.LOITER" and texts(sim)[-1] == "Failsafe activated: entering Hold for 5 seconds\t"
    assert streamed(sim, 7.0, until=lambda s: s.fc.mode == "AUTO.RTL")
    assert sim.t - t_last == pytest.approx(0.5 + 5.0, abs=0.05)  # COM_RC_LOSS_T, then COM_FAIL_ACT_T
    sticks(sim, 0.5)  # back: RTL goes on (OnModeChangeOrDisarm)
    assert sim.fc.mode == "AUTO.RTL" and sim.fc.intended_mode == mode
    assert sim.fc.set_mode("AUTO.LOITER", sim.t)[0]
    sticks(sim, 0.5)
    assert sim.fc.mode == "AUTO.LOITER" and not sim.fc.failsafe_active


@pytest.mark.parametrize("setting", ["except_offboard", "never_seen", "rc_in_mode_4"])
def test_manual_control_loss_is_ignored_where_px4_ignores_it(setting: str) -> None:
    """failsafe.cpp: COM_RCL_EXCEPT bit 2 (Offboard), no sticks at arming (_manual_control_lost_at_arming), and
    COM_RC_IN_MODE 4 (stick input disabled) keep the vehicle in its mode."""
    sim = Sim()
    if setting != "never_seen":
        sim.fc.set_manual_control(0, 0, 0.5, 0, 0.0)
    if setting == "except_offboard":
        assert sim.fc.set_param("COM_RCL_EXCEPT", 4)[0]
    if setting == "rc_in_mode_4":
        assert sim.fc.set_param("COM_RC_IN_MODE", 4)[0]
    sim.offboard_takeoff()
    streamed(sim, 8.0)
    assert sim.fc.mode == "OFFBOARD" and not sim.fc.failsafe_active


# --- 8. (SITL defaults: test_px4_params.py) ----------------------------------------------------------------------

# --- 9. heartbeat -------------------------------------------------------------------------------------------------

def test_heartbeat_flags_follow_px4_v1_16s_control_mode() -> None:
    """streams/HEARTBEAT.hpp + ModeUtil/control_mode.cpp: OFFBOARD is stabilized but neither auto nor guided, and
    only stabilized with an attitude-controlling setpoint; POSCTL has manual input, not guided; AUTO modes are auto
    + guided + stabilized. (PX4 before v1.14 flagged OFFBOARD auto + guided; v1.16 does not.)"""
    F = modes
    assert F.base_mode("OFFBOARD", False) == F.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | F.MAV_MODE_FLAG_STABILIZE_ENABLED
    assert F.base_mode("OFFBOARD", False, attitude_controlled=False) == F.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert F.base_mode("POSCTL", False) == (F.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | F.MAV_MODE_FLAG_STABILIZE_ENABLED
                                            | F.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED)
    assert F.base_mode("AUTO.LOITER", True) & F.MAV_MODE_FLAG_GUIDED_ENABLED
    assert F.system_status(True, True, True) == F.MAV_STATE_CRITICAL
    assert F.system_status(True, False, False) == F.MAV_STATE_ACTIVE
    assert F.system_status(False, False, False) == F.MAV_STATE_UNINIT
    sim = Sim()
    sim.run(0.1)
    assert sim.fc.heartbeat(sim.t)[0] & F.MAV_MODE_FLAG_AUTO_ENABLED  # boots in Hold
    assert sim.fc.set_mode("OFFBOARD", sim.t)[0]
    assert sim.fc.heartbeat(sim.t)[0] == F.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED  # no setpoint yet
    sim.fc.set_setpoint(HOVER, sim.t)
    assert sim.fc.heartbeat(sim.t)[0] & F.MAV_MODE_FLAG_STABILIZE_ENABLED


# --- 10. stricter where PX4 is stricter ---------------------------------------------------------------------------

@pytest.mark.parametrize("frame, mask, text", [
    (7, 8 | 16 | 32 | 64 | 128 | 256 | 2048, "coordinate frame 7 unsupported"),
    (9, 8 | 16 | 32 | 64 | 128 | 256 | 2048, "coordinate frame 9 unsupported"),
    (8, 8 | 16 | 32 | 64 | 128 | 256 | 2048, "invalid"),  # BODY_NED drops a position: nothing left
    (1, 1 | 2 | 4 | 8 | 16 | 32 | 64 | 128 | 256 | 2048, "invalid"),  # a yaw alone
])
def test_setpoints_px4_refuses_are_refused_with_its_text(frame: int, mask: int, text: str) -> None:
    """mavlink_receiver.cpp: LOCAL_NED and BODY_NED only; a BODY_NED position is dropped; nothing left is invalid."""
    with pytest.raises(SetpointError) as err:
        setpoint_from_position_target(mask, frame, (1.0, 1.0, 1.0), (0, 0, 0), (0, 0, 0), 0.3, 0.0)
    assert err.value.px4_text == f"SET_POSITION_TARGET_LOCAL_NED {text}\t"


def test_body_ned_velocity_is_taken_whole_and_turned_by_the_heading() -> None:
    """mavlink_receiver.cpp BODY_NED: one ignored velocity axis ignores the vector; it turns with the yaw only."""
    sp = setpoint_from_position_target(1 | 2 | 4 | 64 | 128 | 256 | 1024, 8, (0, 0, 0), (1.0, 0.0, 0.5), (0, 0, 0),
                                       0.0, 0.2)
    assert sp.frame is SetpointFrame.BODY and sp.velocity == (1.0, 0.0, 0.5)
    with pytest.raises(SetpointError):  # vz ignored alone: the whole velocity goes, nothing is left
        setpoint_from_position_target(1 | 2 | 4 | 32 | 64 | 128 | 256 | 1024, 8, (0, 0, 0), (1, 0, 0), (0, 0, 0),
                                      0.0, 0.0)


def test_nav_dll_act_needs_a_gcs_to_arm_and_acts_when_it_goes() -> None:
    """HealthAndArmingChecks/checks/rcAndDataLinkCheck.cpp: NAV_DLL_ACT set and no GCS -> arming refused ("Preflight
    Fail: No connection to the ground control station"); failsafe.cpp: losing the GCS for COM_DL_LOSS_T (after its
    2.5 s heartbeat timeout) holds COM_FAIL_ACT_T, then acts (2: Return)."""
    sim = Sim()
    assert sim.fc.set_param("NAV_DLL_ACT", 2)[0]
    sim.run(0.1)
    streamed(sim, 0.2)
    assert sim.fc.set_mode("OFFBOARD", sim.t)[0]
    ok, reason = sim.fc.arm(sim.t)
    assert not ok and "ground control station" in reason
    assert "Preflight Fail: No connection to the ground control station\t" in texts(sim)
    t_gcs = sim.t
    sim.fc.gcs_heartbeat(t_gcs)  # one HEARTBEAT of a GCS, then silence
    streamed(sim, 0.1)
    assert sim.fc.arm(sim.t)[0]
    assert streamed(sim, 20.0, until=lambda s: s.fc.failsafe_active)
    assert sim.t - t_gcs == pytest.approx(12.5, abs=0.1) and sim.fc.mode == "AUTO.LOITER"
    assert "Connection to ground station lost\t" in texts(sim)
    assert streamed(sim, 6.0, until=lambda s: s.fc.mode == "AUTO.RTL")


# --- 11. profiles ------------------------------------------------------------------------------------------------

def test_auto_land_descends_fast_above_mpc_land_alt1_and_slow_below_alt2() -> None:
    """FlightTaskAuto.cpp _prepareLandSetpoints: MPC_Z_VEL_MAX_DN (1.5 m/s, capped by MPC_Z_V_AUTO_DN) above
    MPC_LAND_ALT1 (10 m above home), MPC_LAND_SPEED (0.7 m/s) below MPC_LAND_ALT2 (5 m), linear between."""
    sim = Sim()
    sim.offboard_takeoff(z=14.0, settle=12.0)
    assert sim.fc.land(sim.t)[0]
    rates: List[tuple] = []
    sim.run(20.0, each_step=lambda s: s.step_count % 24 == 0 and rates.append((s.pos[2], -s.quad.velocity[2])))
    fast = [v for z, v in rates if 11.0 < z < 12.5]
    slow = [v for z, v in rates if 1.0 < z < 4.0]
    assert fast and sum(fast) / len(fast) == pytest.approx(1.5, abs=0.1)
    assert slow and sum(slow) / len(slow) == pytest.approx(0.7, abs=0.07)


def test_rtl_returns_lower_inside_the_cone_and_waits_at_rtl_descend_alt_with_a_land_delay() -> None:
    """navigator/rtl.cpp calculate_return_alt_from_cone_half_angle: within RTL_MIN_DIST the return altitude is the
    45 deg cone (at least 2 x NAV_ACC_RAD); rtl_direct.cpp: RTL_LAND_DELAY != 0 descends to RTL_DESCEND_ALT over home
    and waits there before landing."""
    sim = Sim()
    sim.offboard_takeoff(z=2.0)
    streamed(sim, 5.0, Setpoint(position=(6.0, 0.0, 2.0)))
    assert sim.fc.set_param("RTL_LAND_DELAY", 3.0)[0] and sim.fc.set_param("RTL_DESCEND_ALT", 4.0)[0]
    assert sim.fc.return_to_launch(sim.t)[0]
    top = [0.0]
    waited: List[float] = []

    def watch(s: Sim) -> None:
        top[0] = max(top[0], s.pos[2])
        if abs(s.pos[0]) < 0.3 and abs(s.pos[2] - 4.0 - IRIS.rest_height) < 0.15:
            waited.append(s.t)
    assert sim.run(60.0, until=lambda s: not s.fc.armed, each_step=watch)
    assert 5.0 < top[0] < 7.0, top[0]  # the 45 deg cone at 6 m from home, not RTL_RETURN_ALT 30 m
    assert waited and waited[-1] - waited[0] > 2.5
    assert "RTL: land at destination\t" in texts(sim)
    assert any(t.startswith("RTL: start return at 6 m") for t in texts(sim))


def test_offboard_takeoff_needs_no_margin_but_the_other_modes_do() -> None:
    """mc_pos_control MulticopterPositionControl.cpp: in OFFBOARD any climb rate (or a height above the vehicle)
    from a fresh setpoint lifts off; the flight tasks want 0.3 m/s or 0.2 m."""
    sim = Sim()
    sim.run(0.1)
    slow = Setpoint(velocity=(0.0, 0.0, 0.1))
    streamed(sim, 0.2, slow)
    assert sim.fc.set_mode("OFFBOARD", sim.t)[0] and sim.fc.arm(sim.t)[0]
    streamed(sim, 3.0, slow)
    assert sim.fc.landed_state == LandedState.IN_AIR and sim.pos[2] > IRIS.rest_height + 0.1


def test_failsafe_state_machine_hold_first_delay_shrinks_for_a_toggling_failsafe() -> None:
    """framework.cpp updateStartDelay: the next delay shrinks while one runs and recovers at a quarter of the rate,
    so a failsafe that toggles still acts in the end."""
    fs = Failsafe()
    p = {"COM_OBL_RC_ACT": 0, "NAV_RCL_ACT": 2, "NAV_DLL_ACT": 0, "COM_RCL_EXCEPT": 0, "COM_DLL_EXCEPT": 0,
         "COM_RC_IN_MODE": 1, "COM_FAIL_ACT_T": 5.0}
    ok = Conditions(offboard_lost=False, manual_lost=False, gcs_lost=True, mission_missing=True, home_missing=False)
    lost = Conditions(offboard_lost=False, manual_lost=True, gcs_lost=True, mission_missing=True, home_missing=False)
    t = 0.0
    fs.update(t, False, FlightMode.OFFBOARD, False, ok, p)
    fs.update(t := t + 0.01, True, FlightMode.OFFBOARD, False, ok, p)
    d = fs.update(t := t + 0.01, True, FlightMode.OFFBOARD, False, lost, p)
    assert d.action is Action.HOLD and d.delayed is Action.RTL and d.notice.startswith("Failsafe activated: entering")
    while d.action is Action.HOLD:
        d = fs.update(t := t + 0.01, True, FlightMode.OFFBOARD, False, lost, p)
    assert d.action is Action.RTL and t == pytest.approx(5.0, abs=0.05)
    assert mode_fallback(FlightMode.AUTO_RTL, lost, 0) is Action.NONE
    assert mode_fallback(FlightMode.OFFBOARD, Conditions(), 7) is Action.DISARM
    assert mode_fallback(FlightMode.AUTO_MISSION, Conditions(), 0) is Action.RTL


# --- details a PX4 user sees ---------------------------------------------------------------------------------------

def test_asking_for_the_mode_already_flown_changes_nothing() -> None:
    """navigator_main.cpp: a mode is activated only when the navigation state changes, so AUTO.LOITER during a
    reposition keeps flying to the point, and AUTO.RTL again does not restart the return."""
    sim = Sim()
    sim.offboard_takeoff(z=3.0)
    assert sim.fc.reposition((15.0, 0.0, None), None, sim.t)[0]
    sim.run(1.0)
    assert sim.fc.set_mode("AUTO.LOITER", sim.t)[0]
    sim.run(12.0)
    assert sim.pos[0] == pytest.approx(15.0, abs=0.2)
    assert sim.fc.set_param("RTL_RETURN_ALT", 6.0)[0] and sim.fc.return_to_launch(sim.t)[0]
    sim.run(3.0)
    starts = sum(t.startswith("RTL: start return") for t in texts(sim))
    assert sim.fc.set_mode("AUTO.RTL", sim.t)[0]
    sim.run(0.5)
    assert sum(t.startswith("RTL: start return") for t in texts(sim)) == starts == 1
    assert "Returning to launch\t" in texts(sim)


def test_disarm_and_terminate_failsafes_as_px4() -> None:
    """failsafe.cpp fromNavDllOrRclActParam: NAV_RCL_ACT 6 disarms ("Disarmed by failsafe") and 5 terminates:
    MAV_STATE_FLIGHT_TERMINATION, no arming until a reboot (the simulator's reset)."""
    for act in (6, 5):
        sim = Sim()
        assert sim.fc.set_param("NAV_RCL_ACT", act)[0]
        takeoff_with_sticks(sim)
        assert streamed(sim, 2.0, until=lambda s: not s.fc.armed)
        assert "Disarmed by failsafe\t" in texts(sim)
        assert not any(t.startswith("RTL") for t in texts(sim))
        assert sim.run(5.0, until=lambda s: s.fc.landed_state == LandedState.ON_GROUND)
        if act == 5:
            assert sim.fc.heartbeat(sim.t)[2] == modes.MAV_STATE_FLIGHT_TERMINATION
            ok, reason = sim.fc.arm(sim.t)
            assert not ok and "terminated" in reason
            sim.fc.reset(sim.t)
            sim.run(1.0)
            assert sim.fc.heartbeat(sim.t)[2] == modes.MAV_STATE_STANDBY


def test_auto_takeoff_climbs_at_mpc_z_v_auto_up_above_mpc_land_alt1() -> None:
    """FlightTaskAuto.cpp: MPC_TKO_SPEED (1.5 m/s) below MPC_LAND_ALT1 above home, MPC_Z_V_AUTO_UP (3 m/s) above;
    landing and a preflight auto-disarm say "Disarmed by landing" / "auto preflight disarming"."""
    sim = Sim()
    sim.run(0.1)
    assert sim.fc.takeoff(sim.t, 20.0)[0] and sim.fc.arm(sim.t)[0]
    rates: List[tuple] = []
    assert sim.run(20.0, until=lambda s: s.fc.mode == "AUTO.LOITER",
                   each_step=lambda s: s.step_count % 24 == 0 and rates.append((s.pos[2], s.quad.velocity[2])))
    low = [v for z, v in rates if 4.0 < z < 8.0]
    high = [v for z, v in rates if 13.0 < z < 16.0]
    assert sum(low) / len(low) == pytest.approx(1.5, abs=0.1) and sum(high) / len(high) == pytest.approx(3.0, abs=0.2)
    assert sim.fc.land(sim.t)[0] and "Landing at current position\t" in texts(sim)
    assert sim.run(40.0, until=lambda s: not s.fc.armed)
    assert texts(sim)[-1] == "Disarmed by landing\t"
