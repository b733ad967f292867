"""MAVLink endpoint: a pymavlink client over loopback UDP flies the simulated PX4. No ROS master.

A real Simulator (no cameras) is stepped here, as SimNode.spin does, with the endpoint ticking after every step;
the client speaks to it through its two PX4-SITL-like links (bound on ephemeral loopback ports, streaming to the
test's own ports). Everything waits in bounded loops: sim seconds and wall seconds.
"""
from __future__ import annotations

import math
import os
import random
import socket
import struct
import threading
import time
from collections import defaultdict
from typing import Callable, Dict, List, Optional, Tuple


os.environ.setdefault("MAVLINK20", "1")  # before pymavlink.mavutil picks its dialect

import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as M  # noqa: E402

from uav_common import frames  # noqa: E402
from uav_sim_bridge.fcu import commands  # noqa: E402
from uav_sim_bridge.fcu import modes as px4_modes  # noqa: E402
from uav_sim_bridge.fcu.modes import LandedState  # noqa: E402
from uav_sim_bridge.fcu.setpoints import (IGNORE_AFX, IGNORE_AFY, IGNORE_AFZ, IGNORE_VX, IGNORE_VY,  # noqa: E402
                                          IGNORE_VZ, IGNORE_YAW_RATE, SetpointError, SetpointFrame)
from uav_sim_bridge.mavlink import (LinkConfig, MavlinkConfig, MavlinkEndpoint, decode_param,  # noqa: E402
                                    encode_param, setpoint_from_local_ned)
from uav_sim_bridge.sim_core import SimConfig, Simulator  # noqa: E402


POSITION_MASK = IGNORE_VX | IGNORE_VY | IGNORE_VZ | IGNORE_AFX | IGNORE_AFY | IGNORE_AFZ | IGNORE_YAW_RATE
NAN = float("nan")
MAX_RTF = 25.0  # the loop never runs the sim faster than this (the endpoint and client get the other core)


# --- pure conversions -------------------------------------------------------------------------------------

def test_param_encoding_is_px4_bytewise() -> None:
    raw, ptype = encode_param(10016, True)
    assert ptype == M.MAV_PARAM_TYPE_INT32
    assert struct.pack("<f", raw) == struct.pack("<i", 10016)  # the int32 bytes, not the number 10016.0
    for v in (0, 1, 5, -1, 255, 9999999, -123456):
        assert decode_param(encode_param(v, True)[0], M.MAV_PARAM_TYPE_INT32) == v
    raw, ptype = encode_param(0.95, False)
    assert ptype == M.MAV_PARAM_TYPE_REAL32
    assert decode_param(raw, ptype) == 0.95  # the float32 comes back as the decimal that was meant
    assert decode_param(struct.unpack("<f", struct.pack("<f", 2.5))[0], M.MAV_PARAM_TYPE_REAL32) == 2.5
    with pytest.raises(ValueError):
        decode_param(1.0, M.MAV_PARAM_TYPE_INT64)


def test_heartbeat_base_mode_is_px4s() -> None:
    """PX4's heartbeat: OFFBOARD is neither auto nor guided (mavros State.guided is False there), AUTO modes are
    both, manual modes carry MANUAL_INPUT."""
    for name in ("CUSTOM_MODE_ENABLED", "GUIDED_ENABLED", "STABILIZE_ENABLED", "AUTO_ENABLED", "MANUAL_INPUT_ENABLED",
                 "SAFETY_ARMED"):
        assert getattr(px4_modes, f"MAV_MODE_FLAG_{name}") == getattr(M, f"MAV_MODE_FLAG_{name}")
    F = M
    assert px4_modes.base_mode("OFFBOARD", True) == (F.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | F.MAV_MODE_FLAG_SAFETY_ARMED
                                                     | F.MAV_MODE_FLAG_STABILIZE_ENABLED)
    assert px4_modes.base_mode("AUTO.MISSION", False) == (F.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                                                          | F.MAV_MODE_FLAG_STABILIZE_ENABLED
                                                          | F.MAV_MODE_FLAG_AUTO_ENABLED
                                                          | F.MAV_MODE_FLAG_GUIDED_ENABLED)
    assert px4_modes.base_mode("POSCTL", False) & F.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    assert not px4_modes.base_mode("AUTO.LOITER", False) & F.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED


def test_setpoint_local_ned_converts_to_enu() -> None:
    sp = setpoint_from_local_ned(POSITION_MASK, M.MAV_FRAME_LOCAL_NED, (3.0, -2.0, -4.0), (NAN,) * 3,
                                 (NAN,) * 3, 0.0, NAN)
    assert sp.frame is SetpointFrame.LOCAL
    assert sp.position == pytest.approx((-2.0, 3.0, 4.0))  # north 3, east -2, down -4 -> ENU
    assert sp.velocity is None and sp.acceleration is None and sp.yaw_rate is None
    assert sp.yaw == pytest.approx(math.pi / 2)  # NED heading north = ENU heading pi/2
    # the x/y ignore bits follow the axes: ignoring NED x (north) ignores ENU y
    vel = setpoint_from_local_ned(0b010111000111, M.MAV_FRAME_LOCAL_NED, (0, 0, 0), (1.0, 2.0, 0.5),
                                  (0, 0, 0), 0.0, 0.3)
    assert vel.frame is SetpointFrame.LOCAL
    assert vel.velocity == pytest.approx((2.0, 1.0, -0.5))
    assert vel.yaw_rate == pytest.approx(-0.3)  # clockwise (NED) -> negative about ENU up


def test_setpoint_body_ned_is_frd_to_flu_and_bad_ones_raise() -> None:
    mask = 0b010111000111  # velocity + yaw rate
    sp = setpoint_from_local_ned(mask, M.MAV_FRAME_BODY_NED, (0, 0, 0), (1.0, 2.0, -0.5), (0, 0, 0), 0.0, 0.0)
    assert sp.frame is SetpointFrame.BODY
    assert sp.velocity == pytest.approx((1.0, -2.0, 0.5))  # forward, right, down -> forward, left, up
    # PX4 v1.16 (mavlink_receiver.cpp): offset frames and FRD frames are unsupported, a BODY_NED position is dropped,
    # FORCE is ignored without an acceleration; each refusal carries PX4's STATUSTEXT
    texts = {}
    for args in ((POSITION_MASK, 1, (NAN, 0.0, -2.0)), (POSITION_MASK, 1, (math.inf, 0.0, -2.0)),
                 (POSITION_MASK, 12, (0.0, 0.0, -2.0)), (POSITION_MASK, M.MAV_FRAME_LOCAL_OFFSET_NED, (1, 1, -1)),
                 (POSITION_MASK, M.MAV_FRAME_BODY_OFFSET_NED, (1, 1, -1)), (POSITION_MASK, 8, (1, 1, -1)),
                 (0xFFF, 1, (0.0, 0.0, -2.0)), (0b111000111111, 1, (0.0, 0.0, -2.0))):
        with pytest.raises(SetpointError) as err:
            setpoint_from_local_ned(args[0], args[1], args[2], (0, 0, 0), (0, 0, 0), 0.0, 0.0)
        texts[args[:2]] = err.value.px4_text
    assert texts[(POSITION_MASK, 1)] is None  # NaN / inf: this simulator's own check, no PX4 text
    assert texts[(POSITION_MASK, 12)] == "SET_POSITION_TARGET_LOCAL_NED coordinate frame 12 unsupported\t"
    assert texts[(POSITION_MASK, 7)] == "SET_POSITION_TARGET_LOCAL_NED coordinate frame 7 unsupported\t"
    assert texts[(POSITION_MASK, 9)] == "SET_POSITION_TARGET_LOCAL_NED coordinate frame 9 unsupported\t"
    assert texts[(POSITION_MASK, 8)] == "SET_POSITION_TARGET_LOCAL_NED invalid\t"  # a BODY_NED position only
    assert texts[(0xFFF, 1)] == "SET_POSITION_TARGET_LOCAL_NED invalid\t"
    assert texts[(0b111000111111, 1)] == "SET_POSITION_TARGET_LOCAL_NED force not supported\t"  # FORCE + accel
    forced = setpoint_from_local_ned(POSITION_MASK | 512, 1, (0.0, 0.0, -2.0), (0, 0, 0), (0, 0, 0), 0.0, 0.0)
    assert forced.position == pytest.approx((0.0, 0.0, 2.0))  # FORCE without an acceleration: ignored


# --- the rig: simulator + endpoint + pymavlink clients ------------------------------------------------------

def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Owner:
    """What the endpoint needs of SimNode: the simulator, its lock and the shared MAV_CMD handling."""

    def __init__(self, sim: Simulator) -> None:
        self.sim = sim
        self.lock = threading.RLock()

    def execute_command_long(self, command: int, params):
        return commands.execute_command_long(self.sim, command, params)


class Client:
    """A pymavlink GCS/SDK: keeps the latest message of each type and every message of the watched types."""

    WATCH = {"COMMAND_ACK", "PARAM_VALUE", "STATUSTEXT", "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK",
             "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM_REACHED", "MISSION_CURRENT", "AUTOPILOT_VERSION",
             "HOME_POSITION", "EXTENDED_SYS_STATE", "HEARTBEAT"}

    def __init__(self, url: str) -> None:
        self.conn = mavutil.mavlink_connection(url, source_system=245, source_component=190)
        self.latest: Dict[str, object] = {}
        self.counts: Dict[str, int] = defaultdict(int)
        self.inbox: List[object] = []
        self.listeners: List[Callable[[object], None]] = []

    def drain(self) -> None:
        for _ in range(2000):
            m = self.conn.recv_match(blocking=False)
            if m is None:
                return
            t = m.get_type()
            if t == "BAD_DATA":
                continue
            assert m.get_srcSystem() == 1 and m.get_srcComponent() == 1, m
            self.latest[t] = m
            self.counts[t] += 1
            if t in self.WATCH:
                self.inbox.append(m)
            for f in self.listeners:
                f(m)

    def take(self, type_: str, pred: Callable[[object], bool] = lambda m: True) -> Optional[object]:
        for i, m in enumerate(self.inbox):
            if m.get_type() == type_ and pred(m):
                return self.inbox.pop(i)
        return None

    def close(self) -> None:
        self.conn.close()


class Rig:
    def __init__(self) -> None:
        self.sim = Simulator(SimConfig(cameras=()))
        self.owner = Owner(self.sim)
        self.api_port, self.gcs_port = free_udp_port(), free_udp_port()
        cfg = MavlinkConfig(links=(LinkConfig("gcs", 0, self.gcs_port, "normal"),
                                   LinkConfig("offboard", 0, self.api_port, "onboard")),
                            mission_retry=0.2, mission_timeout=1.0)
        self.ep = MavlinkEndpoint(self.owner, cfg)
        self.api = Client(f"udpin:127.0.0.1:{self.api_port}")
        self.gcs = Client(f"udpin:127.0.0.1:{self.gcs_port}")
        self.history: Dict[int, Tuple[float, float, float]] = {}  # time_boot_ms -> estimated ENU position
        self.setpoint: Optional[dict] = None
        self._next_sp = 0.0
        self._wall0, self._sim0 = time.monotonic(), self.sim.time
        self.max_rtf = self._paced_rtf = MAX_RTF

    def close(self) -> None:
        self.api.close()
        self.gcs.close()
        self.ep.close()
        self.sim.close()

    @property
    def fc(self):
        return self.sim.fc

    def step(self, n: int = 6) -> None:
        for _ in range(n):
            with self.owner.lock:
                self.sim.step()
                t = self.sim.time
                self.history[int(t * 1000.0) & 0xFFFFFFFF] = self.sim.estimated_state().position
            self.ep.tick(t)
        now = time.monotonic()
        if self.max_rtf != self._paced_rtf:  # restart the pacing reference at a new rate
            self._paced_rtf, self._wall0, self._sim0 = self.max_rtf, now, self.sim.time
        ahead = (self.sim.time - self._sim0) / self.max_rtf - (now - self._wall0)
        if ahead > 0.001:
            time.sleep(ahead)

    def send_setpoint_synced(self) -> None:
        """One SET_POSITION_TARGET_LOCAL_NED, applied before the sim goes on (the 20 Hz stream is in sim time)."""
        before = self.ep.stats["setpoints"] + self.ep.stats["dropped_setpoints"]
        sp = self.setpoint
        self.api.conn.mav.set_position_target_local_ned_send(
            int(self.sim.time * 1000), 1, 1, sp.get("frame", M.MAV_FRAME_LOCAL_NED), sp.get("mask", POSITION_MASK),
            *sp["pos"], 0, 0, 0, 0, 0, 0, sp.get("yaw", 0.0), 0.0)
        deadline = time.monotonic() + 2.0
        while self.ep.stats["setpoints"] + self.ep.stats["dropped_setpoints"] == before:
            assert time.monotonic() < deadline, "the endpoint did not take the setpoint within 2 s"
            time.sleep(0.0005)

    def run(self, sim_seconds: float, until: Optional[Callable[[], bool]] = None, what: str = "",
            wall: float = 20.0) -> None:
        """Step up to sim_seconds (streaming self.setpoint at 20 Hz if set); with `until`, fail unless it holds."""
        t_end = self.sim.time + sim_seconds
        deadline = time.monotonic() + wall
        while self.sim.time < t_end:
            if self.setpoint is not None and self.sim.time >= self._next_sp:
                self.send_setpoint_synced()
                self._next_sp = self.sim.time + 0.05
            self.step()
            self.api.drain()
            self.gcs.drain()
            if until is not None and until():
                return
            assert time.monotonic() < deadline, f"wall timeout waiting for {what}; {self.describe()}"
        assert until is None, f"{sim_seconds} s of sim time passed without {what}; {self.describe()}"

    def describe(self) -> str:
        est = self.sim.estimated_state().position
        return (f"t={self.sim.time:.2f} mode={self.fc.mode} armed={self.fc.armed} landed={self.fc.landed_state!r} "
                f"pos=({est[0]:.2f}, {est[1]:.2f}, {est[2]:.2f}) stats={self.ep.stats}")

    def wait_msg(self, client: Client, type_: str, pred=lambda m: True, sim_seconds: float = 5.0, what: str = ""):
        box = []

        def got() -> bool:
            m = client.take(type_, pred)
            if m is not None:
                box.append(m)
            return bool(box)

        client.drain()
        if not got():
            self.run(sim_seconds, got, what or type_)
        return box[0]

    def command(self, cmd: int, *params: float, client: Optional[Client] = None) -> int:
        c = client or self.api
        p = list(params) + [0.0] * (7 - len(params))
        c.inbox = [m for m in c.inbox if m.get_type() != "COMMAND_ACK"]
        c.conn.mav.command_long_send(1, 1, cmd, 0, *p)
        ack = self.wait_msg(c, "COMMAND_ACK", lambda m: m.command == cmd, what=f"COMMAND_ACK for {cmd}")
        assert ack.target_system == 245 and ack.target_component == 190
        return ack.result

    def set_mode_msg(self, mode: str) -> int:
        """SET_MODE with the PX4 custom mode; answered with COMMAND_ACK for DO_SET_MODE."""
        self.api.inbox = [m for m in self.api.inbox if m.get_type() != "COMMAND_ACK"]
        self.api.conn.mav.set_mode_send(1, px4_modes.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                        px4_modes.mode_to_custom(mode))
        return self.wait_msg(self.api, "COMMAND_ACK", lambda m: m.command == 176, what="SET_MODE ack").result

    def param_set(self, name: str, value, ptype: int):
        self.api.inbox = [m for m in self.api.inbox if m.get_type() != "PARAM_VALUE"]
        raw = value if ptype == M.MAV_PARAM_TYPE_REAL32 else encode_param(value, True)[0]
        self.api.conn.mav.param_set_send(1, 1, name.encode(), raw, ptype)
        return self.wait_msg(self.api, "PARAM_VALUE", lambda m: m.param_id == name, what=f"PARAM_VALUE {name}")

    def ensure_landed_disarmed(self) -> None:
        with self.owner.lock:
            self.sim.reset_world()
        self.setpoint = None
        self.run(3.0, lambda: self.fc.landed_state == LandedState.ON_GROUND, "on the ground after reset")


@pytest.fixture(scope="module")
def rig():
    r = Rig()
    try:
        yield r
    finally:
        r.close()


# --- the flight -------------------------------------------------------------------------------------------

def test_1_heartbeat_health_and_capabilities(rig: Rig) -> None:
    for client in (rig.api, rig.gcs):  # both links: the same vehicle
        hb = rig.wait_msg(client, "HEARTBEAT", sim_seconds=120.0, what="HEARTBEAT")  # 1 Hz wall clock
        assert hb.type == M.MAV_TYPE_QUADROTOR and hb.autopilot == M.MAV_AUTOPILOT_PX4
        assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        assert px4_modes.custom_to_mode(hb.custom_mode) == "AUTO.LOITER" == rig.fc.mode
        assert hb.system_status == M.MAV_STATE_STANDBY
    rig.run(2.0)
    ss = rig.api.latest["SYS_STATUS"]
    for bit in (M.MAV_SYS_STATUS_SENSOR_3D_GYRO, M.MAV_SYS_STATUS_SENSOR_3D_ACCEL, M.MAV_SYS_STATUS_SENSOR_3D_MAG,
                M.MAV_SYS_STATUS_SENSOR_GPS, M.MAV_SYS_STATUS_AHRS, M.MAV_SYS_STATUS_PREARM_CHECK):
        assert ss.onboard_control_sensors_present & ss.onboard_control_sensors_enabled \
            & ss.onboard_control_sensors_health & bit
    gps = rig.api.latest["GPS_RAW_INT"]
    assert gps.fix_type == M.GPS_FIX_TYPE_3D_FIX and gps.satellites_visible >= 6
    lat0, lon0, alt0 = rig.sim.config.home_geodetic
    assert abs(gps.lat / 1e7 - lat0) < 1e-5 and abs(gps.lon / 1e7 - lon0) < 1e-5
    assert rig.api.latest["EXTENDED_SYS_STATE"].landed_state == M.MAV_LANDED_STATE_ON_GROUND
    for name in ("ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "ALTITUDE",
                 "HOME_POSITION", "BATTERY_STATUS"):
        assert name in rig.api.latest, f"{name} not streamed on the offboard link; got {sorted(rig.api.latest)}"
    assert rig.api.latest["BATTERY_STATUS"].battery_remaining == 100
    # time_boot_ms is sim time
    assert abs(rig.api.latest["ATTITUDE"].time_boot_ms / 1000.0 - rig.sim.time) < 1.5

    assert rig.command(520, 1.0) == M.MAV_RESULT_ACCEPTED  # REQUEST_AUTOPILOT_CAPABILITIES
    av = rig.wait_msg(rig.api, "AUTOPILOT_VERSION")
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    rig.api.take("HOME_POSITION")
    rig.api.inbox = [m for m in rig.api.inbox if m.get_type() != "HOME_POSITION"]
    assert rig.command(512, M.MAVLINK_MSG_ID_HOME_POSITION) == M.MAV_RESULT_ACCEPTED  # REQUEST_MESSAGE
    home = rig.wait_msg(rig.api, "HOME_POSITION", sim_seconds=0.5)
    assert abs(home.latitude / 1e7 - lat0) < 1e-6
    assert rig.command(512, 9999) == M.MAV_RESULT_UNSUPPORTED
    # SET_MESSAGE_INTERVAL: ALTITUDE at 5 Hz on the GCS link (1 Hz by default there), at rtf 1 (rates are sim
    # time, capped in wall time); -1 stops a stream, 0 restores the default; unknown ids are unsupported
    assert rig.command(511, M.MAVLINK_MSG_ID_ALTITUDE, 200000, client=rig.gcs) == M.MAV_RESULT_ACCEPTED
    rig.max_rtf = 1.0
    n0 = rig.gcs.counts["ALTITUDE"]
    rig.run(1.2)
    rig.max_rtf = MAX_RTF
    assert 5 <= rig.gcs.counts["ALTITUDE"] - n0 <= 7, rig.gcs.counts["ALTITUDE"] - n0
    assert rig.command(511, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, -1, client=rig.gcs) == M.MAV_RESULT_ACCEPTED
    rig.run(0.5)
    n0 = rig.gcs.counts["GLOBAL_POSITION_INT"]
    rig.run(3.0)
    assert rig.gcs.counts["GLOBAL_POSITION_INT"] == n0
    assert rig.command(511, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 0, client=rig.gcs) == M.MAV_RESULT_ACCEPTED
    rig.run(3.0, lambda: rig.gcs.counts["GLOBAL_POSITION_INT"] > n0, "GLOBAL_POSITION_INT back at its default")
    assert rig.command(511, 9999, 100000) == M.MAV_RESULT_UNSUPPORTED
    assert rig.command(31000, 1.0) == M.MAV_RESULT_UNSUPPORTED  # MAV_CMD unknown to the vehicle


def test_2_parameter_protocol_shares_the_fc_store(rig: Rig) -> None:
    names = rig.fc.param_names()
    rig.api.inbox = [m for m in rig.api.inbox if m.get_type() != "PARAM_VALUE"]
    rig.api.conn.mav.param_request_list_send(1, 1)
    got: Dict[int, object] = {}

    def all_in() -> bool:
        while True:
            m = rig.api.take("PARAM_VALUE")
            if m is None:
                return len(got) == len(names)
            got[m.param_index] = m

    rig.run(600.0, all_in, "the whole parameter list", wall=20.0)  # paced like PX4: about 1000 per second
    assert len(names) > 1000, "PX4's multicopter parameter set"
    assert sorted(got) == list(range(len(names)))
    for i, m in got.items():
        assert m.param_count == len(names) == len(rig.fc.param_names())
        assert m.param_id == names[i]
        is_int = rig.fc.param_is_int(names[i])
        assert m.param_type == (M.MAV_PARAM_TYPE_INT32 if is_int else M.MAV_PARAM_TYPE_REAL32)
        value = decode_param(m.param_value, m.param_type)
        assert value == pytest.approx(rig.fc.get_param(names[i]), rel=1e-6)
    for required in ("MIS_TAKEOFF_ALT", "COM_OF_LOSS_T", "COM_OBL_RC_ACT", "RTL_RETURN_ALT", "MPC_XY_VEL_MAX",
                     "MPC_Z_VEL_MAX_UP", "MAV_TYPE", "SYS_AUTOSTART"):
        assert required in names
    assert decode_param(got[names.index("SYS_AUTOSTART")].param_value, M.MAV_PARAM_TYPE_INT32) == 10015

    echo = rig.param_set("MIS_TAKEOFF_ALT", 3.5, M.MAV_PARAM_TYPE_REAL32)
    assert echo.param_value == pytest.approx(3.5) and rig.fc.get_param("MIS_TAKEOFF_ALT") == 3.5
    rig.api.conn.mav.param_request_read_send(1, 1, b"MIS_TAKEOFF_ALT", -1)
    back = rig.wait_msg(rig.api, "PARAM_VALUE", lambda m: m.param_id == "MIS_TAKEOFF_ALT")
    assert back.param_value == pytest.approx(3.5) and back.param_index == names.index("MIS_TAKEOFF_ALT")
    rig.api.conn.mav.param_request_read_send(1, 1, b"", names.index("RTL_RETURN_ALT"))
    assert rig.wait_msg(rig.api, "PARAM_VALUE", lambda m: m.param_id == "RTL_RETURN_ALT").param_value == 30.0
    echo = rig.param_set("COM_OBL_RC_ACT", 4, M.MAV_PARAM_TYPE_INT32)  # bytewise int
    assert rig.fc.get_param("COM_OBL_RC_ACT") == 4 and decode_param(echo.param_value, echo.param_type) == 4
    assert rig.param_set("COM_OBL_RC_ACT", 5, M.MAV_PARAM_TYPE_INT32) and rig.fc.get_param("COM_OBL_RC_ACT") == 5
    # refused: out of range, read-only; the echo carries the value in force and a STATUSTEXT says why
    rig.api.inbox.clear()
    echo = rig.param_set("MIS_TAKEOFF_ALT", -1.0, M.MAV_PARAM_TYPE_REAL32)  # PX4 minimum 0
    assert echo.param_value == pytest.approx(3.5) and rig.fc.get_param("MIS_TAKEOFF_ALT") == 3.5
    assert rig.wait_msg(rig.api, "STATUSTEXT").severity == M.MAV_SEVERITY_WARNING
    echo = rig.param_set("MAV_TYPE", 13, M.MAV_PARAM_TYPE_INT32)
    assert decode_param(echo.param_value, echo.param_type) == 2


def _assert_refused_commands(rig: Rig) -> None:
    """COMMAND_ACK DENIED / TEMPORARILY_REJECTED / UNSUPPORTED, never silence; the flight goes on."""
    assert rig.command(400, 0.0) == M.MAV_RESULT_TEMPORARILY_REJECTED  # disarm in the air without force
    assert rig.command(176, 1, 99, 0) == M.MAV_RESULT_DENIED  # unknown mode
    assert rig.command(176, 1, px4_modes.MAIN_MANUAL, 0) == M.MAV_RESULT_DENIED  # a PX4 mode the sim does not fly
    assert rig.command(176, 1, NAN, NAN) == M.MAV_RESULT_DENIED
    assert rig.set_mode_msg("OFFBOARD") == M.MAV_RESULT_ACCEPTED
    rig.api.conn.mav.set_mode_send(1, px4_modes.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 42 << 16)
    assert rig.wait_msg(rig.api, "COMMAND_ACK", lambda m: m.command == 176).result == M.MAV_RESULT_DENIED
    assert rig.command(208) == M.MAV_RESULT_UNSUPPORTED  # DO_PARACHUTE: no parachute here
    assert rig.fc.mode == "OFFBOARD" and rig.fc.armed


def _send_bad_input(rig: Rig) -> Dict[str, int]:
    """200 random datagrams, a bad CRC, a truncated packet, a NaN setpoint, an unhandled message; the stats before."""
    before = dict(rig.ep.stats)
    rng = random.Random(9)
    port = rig.ep.local_port("offboard")
    good = M.MAVLink_command_long_message(1, 1, 400, 0, 0.0, 21196.0, 0, 0, 0, 0, 0).pack(M.MAVLink(None, 245, 190))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for i in range(200):
            s.sendto(bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 280))), ("127.0.0.1", port))
            if i % 20 == 0:
                rig.step(2)
        s.sendto(good[:-2] + bytes([good[-2] ^ 0xFF, good[-1]]), ("127.0.0.1", port))  # force disarm, bad CRC
        s.sendto(good[:12], ("127.0.0.1", port))  # truncated
        mc = M.MAVLink_manual_control_message(1, 0, 0, 500, 0, 0).pack(M.MAVLink(None, 245, 190))
        s.sendto(mc, ("127.0.0.1", port))
    rig.api.conn.mav.set_position_target_local_ned_send(0, 1, 1, 1, POSITION_MASK, NAN, 0, -4, 0, 0, 0, 0, 0, 0,
                                                        0, 0)
    return before


def test_3_takeoff_offboard_bad_input_and_land(rig: Rig) -> None:
    assert rig.fc.get_param("MIS_TAKEOFF_ALT") == 3.5
    lpn_errors: List[float] = []

    def check_local_position(m) -> None:
        if m.get_type() == "LOCAL_POSITION_NED":
            enu = rig.history.get(m.time_boot_ms)
            assert enu is not None, f"no sim step at time_boot_ms {m.time_boot_ms}"
            ned = frames.enu_to_ned(enu)
            lpn_errors.append(max(abs(m.x - ned[0]), abs(m.y - ned[1]), abs(m.z - ned[2])))

    rig.api.listeners.append(check_local_position)
    assert rig.command(400, 1.0) == M.MAV_RESULT_ACCEPTED  # arm
    rig.run(2.0, lambda: rig.api.latest["HEARTBEAT"].base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED, "armed heartbeat")
    assert rig.api.latest["HEARTBEAT"].system_status == M.MAV_STATE_ACTIVE
    ground = rig.sim.terrain_height(0.0, 0.0)
    assert rig.command(22, 0, 0, 0, NAN, NAN, NAN, NAN) == M.MAV_RESULT_ACCEPTED  # NAV_TAKEOFF to MIS_TAKEOFF_ALT
    rig.run(3.0, lambda: px4_modes.custom_to_mode(rig.api.latest["HEARTBEAT"].custom_mode) == "AUTO.TAKEOFF",
            "AUTO.TAKEOFF in the heartbeat")
    rig.run(20.0, lambda: rig.fc.mode == "AUTO.LOITER" and rig.api.latest["EXTENDED_SYS_STATE"].landed_state
            == M.MAV_LANDED_STATE_IN_AIR, "takeoff complete")
    rig.run(3.0)
    assert -rig.api.latest["LOCAL_POSITION_NED"].z - ground == pytest.approx(3.5, abs=0.25)

    # OFFBOARD: stream first, then switch; fly to NED (3, -2, -4) facing north
    rig.setpoint = dict(pos=(3.0, -2.0, -4.0), yaw=0.0)
    rig.run(1.0)
    assert rig.command(176, 1, px4_modes.MAIN_OFFBOARD, 0) == M.MAV_RESULT_ACCEPTED
    rig.run(2.0, lambda: px4_modes.custom_to_mode(rig.api.latest["HEARTBEAT"].custom_mode) == "OFFBOARD",
            "OFFBOARD in the heartbeat")

    def at_target() -> bool:
        p = rig.api.latest["LOCAL_POSITION_NED"]
        return (max(abs(p.x - 3.0), abs(p.y + 2.0), abs(p.z + 4.0)) < 0.1
                and math.sqrt(p.vx ** 2 + p.vy ** 2 + p.vz ** 2) < 0.1)

    rig.run(30.0, at_target, "the OFFBOARD setpoint")
    rig.run(1.0)
    assert len(lpn_errors) >= 10 and max(lpn_errors) < 0.1, (len(lpn_errors), max(lpn_errors))
    att = rig.api.latest["ATTITUDE"]
    assert abs(frames.wrap_pi(att.yaw)) < 0.05 and abs(att.roll) < 0.05 and abs(att.pitch) < 0.05
    q = rig.api.latest["ATTITUDE_QUATERNION"]
    assert abs(frames.euler_from_quat((q.q2, q.q3, q.q4, q.q1))[2]) < 0.05
    gpi = rig.api.latest["GLOBAL_POSITION_INT"]
    assert gpi.relative_alt / 1000.0 == pytest.approx(4.0 - rig.fc.home[2], abs=0.15)
    assert gpi.hdg < 300 or gpi.hdg > 35700  # north
    lat, lon, _ = rig.sim.geodetic(frames.ned_to_enu((3.0, -2.0, -4.0)))
    assert abs(gpi.lat / 1e7 - lat) < 2e-6 and abs(gpi.lon / 1e7 - lon) < 2e-6

    _assert_refused_commands(rig)
    # the bad input carries one MANUAL_CONTROL: on PX4 a joystick seen once and then lost is a manual-control loss
    # (NAV_RCL_ACT) in OFFBOARD too, unless COM_RCL_EXCEPT excepts OFFBOARD
    assert rig.param_set("COM_RCL_EXCEPT", 4, M.MAV_PARAM_TYPE_INT32)
    before = _send_bad_input(rig)
    rig.run(3.0)
    st = rig.ep.stats
    assert st["packets_bad"] - before["packets_bad"] >= 195, st
    assert st["unknown_msgs"] > before["unknown_msgs"], st
    assert st["dropped_setpoints"] > before["dropped_setpoints"], st
    assert rig.fc.mode == "OFFBOARD" and rig.fc.armed and rig.fc.landed_state == LandedState.IN_AIR, rig.describe()
    rig.run(3.0)
    assert at_target(), rig.describe()
    assert max(lpn_errors) < 0.1

    # land through MAVLink, see it in EXTENDED_SYS_STATE, auto-disarm in the heartbeat
    assert rig.command(21) == M.MAV_RESULT_ACCEPTED
    rig.setpoint = None
    rig.run(30.0, lambda: rig.api.latest["EXTENDED_SYS_STATE"].landed_state == M.MAV_LANDED_STATE_ON_GROUND,
            "ON_GROUND in EXTENDED_SYS_STATE")
    assert rig.fc.landed_state == LandedState.ON_GROUND
    rig.run(10.0, lambda: not rig.api.latest["HEARTBEAT"].base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED,
            "disarmed heartbeat")
    assert not rig.fc.armed
    assert rig.param_set("COM_RCL_EXCEPT", 0, M.MAV_PARAM_TYPE_INT32)
    rig.api.listeners.remove(check_local_position)


def _upload(rig: Rig, items: List, timeout_sim: float = 5.0) -> int:
    """Mission upload as a GCS does it; returns the MISSION_ACK type."""
    c = rig.api
    c.inbox = [m for m in c.inbox if not m.get_type().startswith("MISSION_")]
    c.conn.mav.mission_count_send(1, 1, len(items), 0)
    box = []

    def done() -> bool:
        while True:
            req = c.take("MISSION_REQUEST_INT")
            if req is None:
                break
            it = items[req.seq]
            c.conn.mav.mission_item_int_send(1, 1, req.seq, it[0], it[1], 0, 1, it[2], it[3], 0, it[4], it[5],
                                             it[6], it[7], 0)
        ack = c.take("MISSION_ACK")
        if ack is not None:
            box.append(ack)
        return bool(box)

    rig.run(timeout_sim, done, "MISSION_ACK")
    return box[0].type


def _latlon(rig: Rig, x: float, y: float) -> Tuple[int, int]:
    lat, lon, _ = rig.sim.geodetic((x, y, 0.0))
    return int(round(lat * 1e7)), int(round(lon * 1e7))


def test_4_mission_protocol_flies_the_items(rig: Rig) -> None:
    rig.ensure_landed_disarmed()
    rel = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    a, b = _latlon(rig, 4.0, 0.0), _latlon(rig, 4.0, 4.0)
    # (frame, command, param1, param2, param4, x, y, z)
    items = [(rel, 22, 0.0, 0.0, NAN, 0, 0, 3.0),
             (rel, 16, 0.0, 0.5, NAN, a[0], a[1], 3.0),
             (rel, 16, 0.0, 0.5, NAN, b[0], b[1], 3.0),
             (rel, 21, 0.0, 0.0, NAN, b[0], b[1], 0.0)]
    assert _upload(rig, items) == M.MAV_MISSION_ACCEPTED
    mi = rig.fc.mission_items
    assert len(mi) == 4 and [int(i.command) for i in mi] == [22, 16, 16, 21]
    assert (mi[1].x, mi[1].y) == pytest.approx((4.0, 0.0), abs=0.02) and mi[1].acceptance_radius == 0.5
    assert (mi[2].x, mi[2].y, mi[2].z) == pytest.approx((4.0, 4.0, 3.0 + (rig.fc.home or (0, 0, 0))[2]), abs=0.02)

    # download it back
    c = rig.api
    c.conn.mav.mission_request_list_send(1, 1, 0)
    assert rig.wait_msg(c, "MISSION_COUNT").count == 4
    for seq in range(4):
        c.conn.mav.mission_request_int_send(1, 1, seq, 0)
        it = rig.wait_msg(c, "MISSION_ITEM_INT", lambda m, s=seq: m.seq == s)
        assert it.command == items[seq][1]
        if seq in (1, 2):
            assert abs(it.x - items[seq][5]) <= 2 and abs(it.y - items[seq][6]) <= 2
            assert it.z == pytest.approx(3.0, abs=0.01) and it.frame == rel
    c.conn.mav.mission_ack_send(1, 1, 0, 0)

    reached: List[int] = []
    currents: List[int] = []

    def on_msg(m) -> None:
        if m.get_type() == "MISSION_ITEM_REACHED":
            reached.append(m.seq)
        elif m.get_type() == "MISSION_CURRENT":
            assert m.total == 4
            currents.append(m.seq)

    c.listeners.append(on_msg)
    assert rig.set_mode_msg("AUTO.MISSION") == M.MAV_RESULT_ACCEPTED
    assert rig.command(400, 1.0) == M.MAV_RESULT_ACCEPTED
    rig.run(90.0, lambda: 3 in reached and rig.fc.landed_state == LandedState.ON_GROUND, "mission NAV_LAND",
            wall=30.0)
    c.listeners.remove(on_msg)
    assert reached == [0, 1, 2, 3], reached
    assert {1, 2, 3} <= set(currents), currents
    p = rig.sim.estimated_state().position
    assert math.hypot(p[0] - 4.0, p[1] - 4.0) < 0.6, rig.describe()


def test_5_mission_upload_stall_refusal_and_clear(rig: Rig) -> None:
    c = rig.api
    before = rig.fc.mission_items
    assert len(before) == 4
    # a client that answers the first request only: requests are repeated, then the upload is abandoned
    c.inbox = [m for m in c.inbox if not m.get_type().startswith("MISSION_")]
    c.conn.mav.mission_count_send(1, 1, 3, 0)
    req = rig.wait_msg(c, "MISSION_REQUEST_INT", lambda m: m.seq == 0)
    c.conn.mav.mission_item_int_send(1, 1, 0, 6, 16, 0, 1, 0, 0, 0, NAN, 0, 0, 3.0, 0)
    ack = rig.wait_msg(c, "MISSION_ACK", sim_seconds=60.0, what="upload timeout")
    assert ack.type == M.MAV_MISSION_OPERATION_CANCELLED and req.seq == 0
    repeats = [m for m in c.inbox if m.get_type() == "MISSION_REQUEST_INT" and m.seq == 1]
    assert len(repeats) >= 2, "the endpoint should ask again for the missing item"
    assert rig.ep.stats["mission_timeouts"] == 1
    assert rig.fc.mission_items == before  # the mission in force is untouched
    # items PX4 v1.14+ refuses: MAV_MISSION_UNSUPPORTED, mission unchanged
    a = _latlon(rig, 1.0, 1.0)
    loiter_turns = [(6, 16, 0, 0, NAN, a[0], a[1], 3.0), (6, 18, 2, 0, 0, a[0], a[1], 3.0)]
    assert _upload(rig, loiter_turns) == M.MAV_MISSION_UNSUPPORTED
    assert _upload(rig, [(2, 183, 1, 1500, 0, 0, 0, 0)]) == M.MAV_MISSION_UNSUPPORTED  # DO_SET_SERVO
    assert _upload(rig, [(6, 178, 1, 5, 0, 0, 0, 0)]) == M.MAV_MISSION_UNSUPPORTED  # a DO item needs MISSION frame
    assert _upload(rig, [(2, 201, 3, 0, 0, 0, 0, 0)]) == M.MAV_MISSION_INVALID_PARAM1  # ROI location w/o position
    assert _upload(rig, [(10, 16, 0, 0, NAN, a[0], a[1], 3.0)]) == M.MAV_MISSION_UNSUPPORTED_FRAME
    assert rig.fc.mission_items == before
    # MISSION_SET_CURRENT 0 restarts; another item is refused with a STATUSTEXT
    c.inbox.clear()
    c.conn.mav.mission_set_current_send(1, 1, 9)  # out of range: refused
    assert rig.wait_msg(c, "STATUSTEXT").severity == M.MAV_SEVERITY_WARNING
    # clear
    c.conn.mav.mission_clear_all_send(1, 1, 0)
    assert rig.wait_msg(c, "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert rig.fc.mission_items == ()
    c.conn.mav.mission_request_list_send(1, 1, 0)
    assert rig.wait_msg(c, "MISSION_COUNT").count == 0
    assert rig.ep.stats["handler_errors"] == 0, rig.ep.stats


def test_5b_gcs_commands_joystick_and_attitude_target(rig: Rig) -> None:
    """What a GCS and an SDK send besides setpoints: COMMAND_INT DO_REPOSITION ("go to"), DO_CHANGE_SPEED,
    DO_SET_HOME, MANUAL_CONTROL in POSCTL, SET_ATTITUDE_TARGET in OFFBOARD."""
    rig.ensure_landed_disarmed()
    c = rig.api
    lat, lon = _latlon(rig, 12.0, 4.0)
    rel = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT

    def command_int(cmd, frame, p1, p2, p3, p4, x, y, z):
        c.inbox = [m for m in c.inbox if m.get_type() != "COMMAND_ACK"]
        c.conn.mav.command_int_send(1, 1, frame, cmd, 0, 0, p1, p2, p3, p4, x, y, z)
        return rig.wait_msg(c, "COMMAND_ACK", lambda m: m.command == cmd, what=f"ack {cmd}").result

    flags = 1  # MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
    assert command_int(192, rel, -1, flags, 0, NAN, lat, lon, 4.0) == M.MAV_RESULT_DENIED  # on the ground
    assert rig.command(22, 0, 0, 0, NAN, NAN, NAN, rig.sim.origin_geodetic[2] + 3.0) == M.MAV_RESULT_ACCEPTED
    assert rig.command(400, 1.0) == M.MAV_RESULT_ACCEPTED  # NAV_TAKEOFF changes the mode; arming is separate
    rig.run(30.0, lambda: rig.fc.mode == "AUTO.LOITER" and not rig.fc.landed, "takeoff done", wall=30.0)
    assert rig.command(178, 1, 2.0, -1) == M.MAV_RESULT_ACCEPTED  # DO_CHANGE_SPEED 2 m/s
    assert command_int(192, rel, -1, flags, 0, 90.0, lat, lon, 4.0) == M.MAV_RESULT_ACCEPTED
    top = [0.0]

    def near() -> bool:
        v = rig.sim.estimated_state().velocity
        top[0] = max(top[0], math.hypot(v[0], v[1]))
        p = rig.sim.estimated_state().position
        return math.hypot(p[0] - 12.0, p[1] - 4.0) < 0.2 and abs(p[2] - 4.0 - rig.fc.home[2]) < 0.2
    rig.run(60.0, near, "DO_REPOSITION target", wall=30.0)
    assert rig.fc.mode == "AUTO.LOITER" and 1.7 < top[0] < 2.3, (rig.describe(), top[0])
    assert abs(frames.wrap_pi(frames.yaw_of(rig.sim.true_state().orientation))) < 0.1  # 90 deg NED = east
    # DO_SET_HOME here (param1 = 1), then at a given place (params 5-7)
    assert rig.command(179, 1.0) == M.MAV_RESULT_ACCEPTED
    assert math.hypot(rig.fc.home[0] - 12.0, rig.fc.home[1] - 4.0) < 0.3
    h_lat, h_lon = _latlon(rig, 0.0, 0.0)  # COMMAND_INT: float32 COMMAND_LONG params cannot carry lat/lon to 1 cm
    amsl = M.MAV_FRAME_GLOBAL_INT
    assert command_int(179, amsl, 0.0, 0, 0, 0, h_lat, h_lon, rig.sim.origin_geodetic[2]) == M.MAV_RESULT_ACCEPTED
    assert math.hypot(*rig.fc.home[:2]) < 0.05, rig.fc.home
    # a GCS virtual joystick in POSCTL: forward stick flies along the heading (east), released it holds. In the
    # air POSCTL needs manual control first (TEMPORARILY_REJECTED without it, as PX4's mode check answers)
    assert rig.set_mode_msg("POSCTL") == M.MAV_RESULT_TEMPORARILY_REJECTED
    c.conn.mav.manual_control_send(1, 0, 0, 500, 0, 0)
    rig.run(0.05)
    assert rig.set_mode_msg("POSCTL") == M.MAV_RESULT_ACCEPTED
    x0 = rig.sim.estimated_state().position[0]
    for _ in range(40):  # 2 s at 20 Hz
        c.conn.mav.manual_control_send(1, 500, 0, 500, 0, 0)
        rig.run(0.05)
    assert rig.sim.estimated_state().position[0] - x0 > 3.0 and rig.fc.mode == "POSCTL", rig.describe()
    rig.fc.set_param("COM_RCL_EXCEPT", 4)  # the joystick stops now: no manual-control-loss failsafe in OFFBOARD
    # SET_ATTITUDE_TARGET (NED quaternion, body-rate bits ignored): hover thrust holds, a NaN one is dropped
    hover = rig.fc.get_param("MPC_THR_HOVER")
    q_level = [1.0, 0.0, 0.0, 0.0]
    dropped = rig.ep.stats["dropped_setpoints"]
    c.conn.mav.set_attitude_target_send(0, 1, 1, 7, q_level, 0, 0, 0, hover)
    rig.run(0.05)
    assert rig.set_mode_msg("OFFBOARD") == M.MAV_RESULT_ACCEPTED  # one attitude setpoint is enough
    for i in range(40):
        c.conn.mav.set_attitude_target_send(0, 1, 1, 7, q_level, 0, 0, 0, hover)
        if i == 20:
            c.conn.mav.set_attitude_target_send(0, 1, 1, 7, [NAN, 0, 0, 0], 0, 0, 0, hover)
            c.conn.mav.set_attitude_target_send(0, 1, 1, 7, q_level, 0, 0, 0, 1.5)
        rig.run(0.05)
    assert rig.fc.mode == "OFFBOARD" and not rig.fc.landed, rig.describe()
    assert rig.ep.stats["dropped_setpoints"] == dropped + 2
    rig.fc.set_param("COM_RCL_EXCEPT", 0)
    rig.ensure_landed_disarmed()


def test_6_other_targets_ignored_and_busy_port_leaves_link_out(rig: Rig) -> None:
    before = rig.ep.stats["not_for_us"]
    rig.api.inbox.clear()
    rig.api.conn.mav.command_long_send(7, 1, 400, 0, 1.0, 0, 0, 0, 0, 0, 0)  # arm system 7: not us
    rig.api.conn.mav.command_long_send(1, 100, 400, 0, 1.0, 0, 0, 0, 0, 0, 0)  # a camera component: not us
    rig.run(2.0, lambda: rig.ep.stats["not_for_us"] >= before + 2, "both commands ignored")
    assert rig.api.take("COMMAND_ACK") is None and not rig.fc.armed
    # a second endpoint on a port in use: logged, that link left out, nothing raised; close is idempotent
    warnings: List[str] = []
    busy = MavlinkConfig(links=(LinkConfig("busy", rig.ep.local_port("offboard"), 0),))
    other = MavlinkEndpoint(rig.owner, busy, log_warn=warnings.append)
    assert other.links == [] and "no link bound" in other.describe() and "cannot bind" in warnings[0]
    other.tick(rig.sim.time)
    other.close()
    other.close()
    with pytest.raises(KeyError):
        other.local_port("busy")
