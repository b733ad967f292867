"""Mission items as PX4 accepts them (mission.py) and the camera trigger they drive (camera_trigger.py). No ROS."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as M

from uav_sim_bridge.fcu import camera_trigger, mission
from uav_sim_bridge.fcu.camera_trigger import CameraTrigger
from uav_sim_bridge.fcu.mission import MissionCommand, MissionItemError, check_accepted, item_from_wire, item_to_wire

HOME_GEO = (47.397742, 8.545594, 488.0)
HOME = (0.0, 0.0, 0.055)


def test_command_and_result_numbers_are_mavlinks() -> None:
    for cmd in MissionCommand:
        assert getattr(M, f"MAV_CMD_{cmd.name}") == cmd.value, cmd
    assert (mission.MAV_MISSION_UNSUPPORTED, mission.MAV_MISSION_UNSUPPORTED_FRAME) == (
        M.MAV_MISSION_UNSUPPORTED, M.MAV_MISSION_UNSUPPORTED_FRAME)
    assert (mission.MAV_MISSION_INVALID, mission.MAV_MISSION_INVALID_PARAM1) == (
        M.MAV_MISSION_INVALID, M.MAV_MISSION_INVALID_PARAM1)
    for name in ("GLOBAL", "LOCAL_NED", "MISSION", "GLOBAL_RELATIVE_ALT", "LOCAL_ENU", "GLOBAL_INT"):
        assert getattr(M, f"MAV_FRAME_{name}") == getattr(mission, f"FRAME_{name.replace('RELATIVE', 'REL')}")


@pytest.mark.parametrize("frame, command, param1, result", [
    (6, 16, 0, 0), (3, 22, 0, 0), (6, 31, 0, 0), (0, 195, 0, 0),  # position items, global frames
    (2, 178, 1, 0), (2, 177, 1, 0), (2, 93, 5, 0), (2, 2000, 0, 0), (2, 206, 10, 0), (2, 205, 0, 0),
    (2, 1000, 0, 0), (2, 189, 0, 0), (2, 20, 0, 0), (2, 201, 0, 0),  # MISSION-frame items
    (6, 18, 0, 3),  # NAV_LOITER_TURNS: gone from PX4
    (2, 183, 1, 3),  # DO_SET_SERVO: gone from PX4 v1.14
    (6, 178, 1, 3),  # a DO item with a global frame
    (2, 16, 0, 3),  # a waypoint without a position
    (6, 20, 0, 3),  # RTL in a global frame
    (10, 16, 0, 2), (7, 16, 0, 2),  # frames PX4 does not take
    (6, 201, 1, 6), (2, 201, 3, 6),  # ROI modes that do not fit the frame
    (4, 16, 0, 0), (1, 20, 0, 0),  # beyond PX4: the thesis's local frames
])
def test_upload_rule_is_px4s(frame: int, command: int, param1: float, result: int) -> None:
    if result == 0:
        check_accepted(frame, command, param1)
    else:
        with pytest.raises(MissionItemError) as err:
            check_accepted(frame, command, param1)
        assert err.value.result == result, str(err.value)


def test_wire_round_trip_and_conversions() -> None:
    lat, lon = 47.3978, 8.5457
    wire = (6, 2.0, 0.5, 0.0, 90.0, lat, lon, 3.0)
    it = item_from_wire(wire, 16, HOME_GEO, HOME)
    assert item_to_wire(it) == wire  # a download returns what was uploaded
    assert it.z == pytest.approx(3.055) and it.hold_time == 2.0 and it.acceptance_radius == 0.5
    assert it.yaw == pytest.approx(0.0, abs=1e-9)  # 90 deg NED (east) = 0 rad ENU
    assert it.x > 0 and it.y > 0
    amsl = item_from_wire((5, 0, 0, 0, math.nan, lat, lon, 495.0), 16, HOME_GEO, HOME)
    assert amsl.z == pytest.approx(7.0) and amsl.yaw is None
    speed = item_from_wire((2, 1.0, 4.0, -1.0, 0.0, 0.0, 0.0, 0.0), 178, HOME_GEO, HOME)
    assert speed.params[:2] == (1.0, 4.0) and item_to_wire(speed)[0] == 2
    with pytest.raises(MissionItemError) as err:
        item_from_wire((6, 0, 0, 0, 0, math.nan, lon, 3.0), 16, HOME_GEO, HOME)
    assert err.value.result == mission.MAV_MISSION_INVALID


def test_vtol_items_make_the_mission_infeasible_not_the_upload() -> None:
    items = mission.checked_items([mission.MissionItem(0, 0, 3, command=MissionCommand.NAV_VTOL_TAKEOFF)])
    assert "not a VTOL" in mission.infeasible_reason(items)
    assert mission.infeasible_reason(mission.checked_items([mission.MissionItem(0, 0, 3)])) is None


def test_mission_capacity_is_px4_sitls_on_every_upload_path() -> None:
    """PX4 SITL stores 10000 items (boards/px4/sitl/default.px4board, CONFIG_NUM_MISSION_ITMES_SUPPORTED) and
    answers more with MAV_MISSION_NO_SPACE; the flight controller's own upload (mavros mission/push) holds the same."""
    from uav_sim_bridge.fcu.controller import FlightController

    assert mission.MAX_MISSION_ITEMS == 10000 and mission.MAV_MISSION_NO_SPACE == M.MAV_MISSION_NO_SPACE
    full = [mission.MissionItem(float(i % 50), 0.0, 3.0) for i in range(mission.MAX_MISSION_ITEMS)]
    assert len(mission.checked_items(full)) == mission.MAX_MISSION_ITEMS
    with pytest.raises(MissionItemError, match="10001 items.*at most 10000") as err:
        mission.checked_items(full + [mission.MissionItem(0.0, 0.0, 3.0)])
    assert err.value.result == M.MAV_MISSION_NO_SPACE
    fc = FlightController()
    ok, reason = fc.upload_mission(full[:3])
    assert ok, reason
    ok, reason = fc.upload_mission(full + full[:1])
    assert not ok and "at most 10000" in reason and len(fc.mission_items) == 3  # the mission in force stays
    ok, reason = fc.upload_mission(full)
    assert ok and len(fc.mission_items) == mission.MAX_MISSION_ITEMS, reason


def test_camera_interval_distance_and_single_shots() -> None:
    cam = CameraTrigger()
    pose = ((0.0, 0.0, 5.0), (0.0, 0.0, 0.0, 1.0))
    assert "every 0.5 s, 3 in all" in cam.command(camera_trigger.IMAGE_START_CAPTURE, (0, 0.5, 3), 0.0)
    shots = []
    for i in range(40):  # 2 s at 20 Hz
        shots += cam.update(i * 0.05, *pose)
    assert [s.index for s in shots] == [0, 1, 2] and [round(s.t, 2) for s in shots] == [0.0, 0.5, 1.0]
    cam.command(camera_trigger.DO_SET_CAM_TRIGG_DIST, (2.0, 0, 1), 2.0)  # every 2 m, and one now
    shots = []
    for i in range(102):  # 10.1 m along x
        shots += cam.update(2.0 + i * 0.1, (i * 0.1, 0.0, 5.0), pose[1])
    assert len(shots) == 1 + 5 and shots[0].index == 3
    cam.command(camera_trigger.DO_TRIGGER_CONTROL, (0, 1, -1), 20.0)  # disable, reset the counter
    cam.command(camera_trigger.DO_DIGICAM_CONTROL, (0, 0, 0, 0, 1), 20.0)
    assert cam.update(20.0, *pose) == [] and cam.count == 0
    cam.command(camera_trigger.DO_TRIGGER_CONTROL, (1, 0, -1), 21.0)
    cam.command(camera_trigger.DO_DIGICAM_CONTROL, (0, 0, 0, 0, 1), 21.0)
    assert [s.index for s in cam.update(21.0, *pose)] == [0]
    assert "stopped" in cam.command(camera_trigger.DO_SET_CAM_TRIGG_DIST, (0,), 22.0)
    assert "one image" in cam.command(camera_trigger.IMAGE_START_CAPTURE, (0, math.nan, math.nan), 22.0)
