"""MAVLink endpoint under faulty or hostile clients: oversized and competing mission uploads, stalled and trickling
uploads, repeated parameter lists, 16-character and malformed parameter names. No ROS master.

A real Simulator (no cameras, stepped only where a test needs sim time to pass: the mission timeout runs in sim
time, as PX4 SITL's) behind the endpoint; pymavlink clients on loopback. Every wait is a bounded wall-clock loop,
and the timeouts under test are set short in the config.
"""
from __future__ import annotations

import os
import time
from typing import Callable, Iterator, List, Optional


os.environ.setdefault("MAVLINK20", "1")  # before pymavlink.mavutil picks its dialect

import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as M  # noqa: E402

from uav_sim_bridge.fcu.mission import MAX_MISSION_ITEMS  # noqa: E402
from uav_sim_bridge.mavlink import LinkConfig, MavlinkConfig, MavlinkEndpoint, decode_param, encode_param  # noqa: E402
from uav_sim_bridge.mavlink.mission_protocol import MissionUpload, upload_stalled  # noqa: E402
from uav_sim_bridge.mavlink.param_protocol import param_name  # noqa: E402
from uav_sim_bridge.mavlink.transport import PX4_MAX_MISSION_ITEMS  # noqa: E402
from uav_sim_bridge.sim_core import SimConfig, Simulator  # noqa: E402

from test_mavlink_endpoint import Owner, free_udp_port  # noqa: E402  (the endpoint tests' rig parts)


NAN = float("nan")
WALL = 10.0  # s: the longest any single wait here may take
MISSION_TIMEOUT = 1.0  # s (sim and wall) without progress before an upload is abandoned (PX4: 5 s)
ITEM_BUDGET = 0.1  # s per announced item for the whole upload
PARAM_LIST_INTERVAL = 60.0  # s between two full parameter lists to one peer (aged by hand below)


class Peer:
    """A pymavlink client that keeps every message of the types a test waits for."""

    KEEP = {"MISSION_ACK", "MISSION_REQUEST_INT", "STATUSTEXT", "PARAM_VALUE"}

    def __init__(self, url: str, sysid: int) -> None:
        self.conn = mavutil.mavlink_connection(url, source_system=sysid, source_component=190)
        self.inbox: List[object] = []

    @property
    def mav(self):
        return self.conn.mav

    def drain(self) -> None:
        for _ in range(5000):
            m = self.conn.recv_match(blocking=False)
            if m is None:
                return
            if m.get_type() in self.KEEP:
                self.inbox.append(m)

    def clear(self) -> None:
        self.drain()
        self.inbox.clear()

    def of(self, type_: str) -> List[object]:
        self.drain()
        return [m for m in self.inbox if m.get_type() == type_]

    def wait(self, type_: str, pred: Callable[[object], bool] = lambda m: True, wall: float = WALL,
             what: str = "") -> object:
        """The first kept message of type_ matching pred (removed from the inbox); fails after ``wall`` s."""
        deadline = time.monotonic() + wall
        while True:
            self.drain()
            for i, m in enumerate(self.inbox):
                if m.get_type() == type_ and pred(m):
                    return self.inbox.pop(i)
            assert time.monotonic() < deadline, f"no {what or type_} within {wall} s"
            time.sleep(0.005)

    def close(self) -> None:
        self.conn.close()


class Rig:
    """Endpoint on two links; ``api`` and ``gcs`` are the links' default peers, ``other`` a second peer on the
    offboard link (its own UDP port, as a second SDK on the same machine would be)."""

    def __init__(self) -> None:
        self.sim = Simulator(SimConfig(cameras=()))
        self.warnings: List[str] = []
        api_port, gcs_port = free_udp_port(), free_udp_port()
        cfg = MavlinkConfig(links=(LinkConfig("gcs", 0, gcs_port, "normal"),
                                   LinkConfig("offboard", 0, api_port, "onboard")),
                            mission_retry=0.2, mission_timeout=MISSION_TIMEOUT, mission_item_budget=ITEM_BUDGET,
                            param_list_interval=PARAM_LIST_INTERVAL)
        self.ep = MavlinkEndpoint(Owner(self.sim), cfg, log_warn=self.warnings.append)
        self.api = Peer(f"udpin:127.0.0.1:{api_port}", 245)
        self.gcs = Peer(f"udpin:127.0.0.1:{gcs_port}", 246)
        self.other = Peer(f"udpout:127.0.0.1:{self.ep.local_port('offboard')}", 247)
        for peer in (self.api, self.gcs):  # a udpin client answers whoever it last heard: hear the endpoint first
            assert peer.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=WALL) is not None, "no heartbeat"

    @property
    def fc(self):
        return self.sim.fc

    def peers(self) -> List[Peer]:
        return [self.api, self.gcs, self.other]

    def clear(self) -> None:
        for p in self.peers():
            p.clear()
        self.warnings.clear()

    def close(self) -> None:
        for p in self.peers():
            p.close()
        self.ep.close()
        self.sim.close()


@pytest.fixture(scope="module")
def rig() -> Iterator[Rig]:
    r = Rig()
    try:
        yield r
    finally:
        r.close()


@pytest.fixture
def clean(rig: Rig) -> Iterator[Rig]:
    """The rig with empty inboxes, and no upload left in progress by the test."""
    rig.clear()
    yield rig
    deadline = time.monotonic() + WALL
    while rig.ep._upload is not None:
        assert time.monotonic() < deadline, "an upload was still in progress after the test"
        time.sleep(0.02)


def _latlon(rig: Rig, x: float, y: float):
    lat, lon, _ = rig.sim.geodetic((x, y, 0.0))
    return int(round(lat * 1e7)), int(round(lon * 1e7))


def send_item(peer: Peer, rig: Rig, seq: int) -> None:
    """A waypoint MISSION_ITEM_INT at 3 m, seq metres east of home."""
    lat, lon = _latlon(rig, float(seq), 0.0)
    peer.mav.mission_item_int_send(1, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 16, 0, 1, 0, 0.5, 0, NAN,
                                   lat, lon, 3.0, 0)


def upload(peer: Peer, rig: Rig, count: int, wall: float = WALL) -> int:
    """A whole upload as a GCS does it (answering every request at once); the final MISSION_ACK type."""
    peer.mav.mission_count_send(1, 1, count, 0)
    deadline = time.monotonic() + wall
    while True:
        peer.drain()
        for m in list(peer.inbox):
            if m.get_type() == "MISSION_REQUEST_INT":
                peer.inbox.remove(m)
                send_item(peer, rig, m.seq)
            elif m.get_type() == "MISSION_ACK":
                peer.inbox.remove(m)
                return m.type
        assert time.monotonic() < deadline, "upload did not end within the wall limit"
        time.sleep(0.005)


def statustext(peer: Peer, part: str, severity: Optional[int] = None) -> str:
    """The text of the first STATUSTEXT holding ``part`` (of ``severity`` if given): a bounded wait, since it
    follows its MISSION_ACK in a datagram of its own."""
    return peer.wait("STATUSTEXT", lambda m: part in m.text and severity in (None, m.severity),
                     what=f"a STATUSTEXT with {part!r}").text


def advance_sim(rig: Rig, seconds: float) -> None:
    """Step the simulator (disarmed on the ground) by ``seconds`` of sim time, as its loop would, under its lock."""
    with rig.ep.owner.lock:
        t_end = rig.sim.time + seconds
        while rig.sim.time < t_end:
            rig.sim.step()


def wait_no_upload(rig: Rig) -> None:
    deadline = time.monotonic() + WALL
    while rig.ep._upload is not None:
        assert time.monotonic() < deadline, "the upload slot was not freed"
        time.sleep(0.01)


# --- mission uploads ---------------------------------------------------------------------------------------

def test_px4_mission_item_limit() -> None:
    assert MAX_MISSION_ITEMS == 10000 and PX4_MAX_MISSION_ITEMS == MAX_MISSION_ITEMS  # one figure, fcu.mission's
    assert MavlinkConfig().mission_max_items == MAX_MISSION_ITEMS


def test_an_upload_stalls_only_once_both_clocks_passed_the_timeout() -> None:
    """PX4 SITL times the 5 s on its lockstep (sim) clock; a client is paced on the wall clock."""
    up = MissionUpload(None, ("127.0.0.1", 1), 245, 190, 3, last_progress=10.0, last_progress_sim=100.0)
    assert upload_stalled(up, wall=15.1, sim=105.1, timeout=5.0)
    assert not upload_stalled(up, wall=60.0, sim=104.9, timeout=5.0)  # paused or slow physics: PX4 waits too
    assert not upload_stalled(up, wall=14.9, sim=160.0, timeout=5.0)  # rtf >> 1: the client still has its 5 s
    assert not upload_stalled(up, wall=15.0, sim=105.0, timeout=5.0)  # "more than" the timeout, as PX4's check


def test_mission_count_above_limit_is_no_space_and_buffers_nothing(clean: Rig) -> None:
    rig = clean
    before = rig.fc.mission_items
    rig.api.mav.mission_count_send(1, 1, MAX_MISSION_ITEMS + 1, 0)
    ack = rig.api.wait("MISSION_ACK")
    assert ack.type == M.MAV_MISSION_NO_SPACE and ack.target_system == 245
    assert statustext(rig.api, "max 10000 items")
    time.sleep(0.5)  # longer than mission_retry: a buffered upload would have asked for item 0 by now
    assert rig.api.of("MISSION_REQUEST_INT") == [] and rig.ep._upload is None
    assert rig.fc.mission_items == before
    assert any("10001 items announced, at most 10000" in w for w in rig.warnings), rig.warnings
    # the largest count PX4 takes is accepted: the first item is asked for; the client then cancels
    rig.api.mav.mission_count_send(1, 1, MAX_MISSION_ITEMS, 0)
    assert rig.api.wait("MISSION_REQUEST_INT").seq == 0
    assert rig.ep._upload is not None and rig.ep._upload.count == MAX_MISSION_ITEMS
    rig.api.mav.mission_ack_send(1, 1, M.MAV_MISSION_OPERATION_CANCELLED, 0)
    deadline = time.monotonic() + WALL
    while rig.ep._upload is not None:
        assert time.monotonic() < deadline
        time.sleep(0.01)


def test_second_peer_denied_while_an_upload_runs(clean: Rig) -> None:
    rig = clean
    rig.api.mav.mission_count_send(1, 1, 2, 0)
    assert rig.api.wait("MISSION_REQUEST_INT").seq == 0
    for peer in (rig.other, rig.gcs):  # same link, other port; and the other link
        peer.mav.mission_count_send(1, 1, 1, 0)
        ack = peer.wait("MISSION_ACK")
        assert ack.type == M.MAV_MISSION_DENIED and ack.target_system == peer.conn.mav.srcSystem
        assert statustext(peer, "busy")
        send_item(peer, rig, 0)  # an item from the refused peer changes nothing
    assert any("busy with" in w for w in rig.warnings), rig.warnings
    assert rig.other.of("MISSION_REQUEST_INT") == [] and rig.gcs.of("MISSION_REQUEST_INT") == []
    # the first upload goes on undisturbed, then the slot is free for the other peer
    send_item(rig.api, rig, 0)
    assert rig.api.wait("MISSION_REQUEST_INT", lambda m: m.seq == 1).seq == 1
    send_item(rig.api, rig, 1)
    assert rig.api.wait("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert len(rig.fc.mission_items) == 2
    assert upload(rig.other, rig, 3) == M.MAV_MISSION_ACCEPTED
    assert len(rig.fc.mission_items) == 3


def test_vanished_uploader_times_out_in_sim_time_and_frees_the_slot(clean: Rig) -> None:
    rig = clean
    before, timeouts = rig.fc.mission_items, rig.ep.stats["mission_timeouts"]
    rig.api.mav.mission_count_send(1, 1, 4, 0)  # ... and never answers
    assert rig.api.wait("MISSION_REQUEST_INT").seq == 0
    rig.other.mav.mission_count_send(1, 1, 1, 0)
    assert rig.other.wait("MISSION_ACK").type == M.MAV_MISSION_DENIED
    # the timeout's wall time passes with physics not stepping: PX4 SITL, frozen in lockstep, would not time out
    time.sleep(MISSION_TIMEOUT + 0.3)
    assert rig.ep._upload is not None and rig.api.of("MISSION_ACK") == []
    assert len([m for m in rig.api.of("MISSION_REQUEST_INT") if m.seq == 0]) >= 2  # asked again meanwhile
    advance_sim(rig, MISSION_TIMEOUT + 0.1)
    ack = rig.api.wait("MISSION_ACK", what="the stalled upload's cancel")
    assert ack.type == M.MAV_MISSION_OPERATION_CANCELLED
    assert statustext(rig.api, "Operation timeout", M.MAV_SEVERITY_CRITICAL)  # PX4's text and severity
    assert rig.ep.stats["mission_timeouts"] == timeouts + 1 and rig.fc.mission_items == before
    assert any("timed out at item 0/4" in w for w in rig.warnings), rig.warnings
    assert upload(rig.other, rig, 1) == M.MAV_MISSION_ACCEPTED


def test_trickled_upload_times_out_after_its_last_item_and_a_new_upload_is_accepted(clean: Rig) -> None:
    """Each item inside the timeout keeps the upload alive however long it takes in all (PX4's per-message
    timeout); once items stop coming, it is abandoned that timeout after the last one, and the slot is free."""
    rig = clean
    before, timeouts = rig.fc.mission_items, rig.ep.stats["mission_timeouts"]
    count = 30  # deadline for the whole upload 1.0 + 30 * 0.1 = 4 s of wall time: not what ends this one
    rig.api.mav.mission_count_send(1, 1, count, 0)
    for seq in range(2):
        rig.api.wait("MISSION_REQUEST_INT", lambda m, seq=seq: m.seq == seq)
        time.sleep(0.6 * MISSION_TIMEOUT)
        advance_sim(rig, 0.6 * MISSION_TIMEOUT)
        send_item(rig.api, rig, seq)
    rig.api.wait("MISSION_REQUEST_INT", lambda m: m.seq == 2)  # 1.2 timeouts in all on both clocks: going on
    assert rig.ep._upload is not None and rig.api.of("MISSION_ACK") == []
    advance_sim(rig, MISSION_TIMEOUT + 0.1)  # ... and the client stops
    ack = rig.api.wait("MISSION_ACK", what="the trickled upload's cancel")
    assert ack.type == M.MAV_MISSION_OPERATION_CANCELLED
    assert any("timed out at item 2/30" in w for w in rig.warnings), rig.warnings
    assert rig.ep.stats["mission_timeouts"] == timeouts + 1 and rig.fc.mission_items == before
    wait_no_upload(rig)
    assert upload(rig.gcs, rig, 2) == M.MAV_MISSION_ACCEPTED and len(rig.fc.mission_items) == 2


def test_trickling_uploader_is_cut_off_at_the_upload_deadline(clean: Rig) -> None:
    """Each item comes just inside the no-progress timeout, so only the deadline for the whole upload
    (mission_timeout + count * mission_item_budget) stops it."""
    rig = clean
    before, timeouts = rig.fc.mission_items, rig.ep.stats["mission_timeouts"]
    count = 5  # deadline 1.0 + 5 * 0.1 = 1.5 s; at one item per 0.6 s the upload would need 3 s
    t0 = time.monotonic()
    rig.api.mav.mission_count_send(1, 1, count, 0)
    sent = 0
    ack: Optional[object] = None
    while ack is None:
        assert time.monotonic() - t0 < WALL, "the trickling upload was never cut off"
        req = rig.api.wait("MISSION_REQUEST_INT", lambda m: m.seq == sent, wall=WALL)
        time.sleep(0.6)
        acks = rig.api.of("MISSION_ACK")
        if acks:
            ack = acks[0]
            break
        send_item(rig.api, rig, req.seq)
        sent += 1
    assert ack.type == M.MAV_MISSION_OPERATION_CANCELLED and 1 <= sent < count, sent
    assert statustext(rig.api, "too slow")
    assert rig.ep.stats["mission_timeouts"] == timeouts + 1 and rig.fc.mission_items == before
    assert any("too slow at item" in w for w in rig.warnings), rig.warnings
    assert upload(rig.other, rig, 1) == M.MAV_MISSION_ACCEPTED  # the slot is free again


# --- parameters ----------------------------------------------------------------------------------------------

def _list_sizes(peers: List[Peer], n: int, wall: float = WALL) -> List[int]:
    """Collect every peer's PARAM_VALUEs (all at once: a socket left unread overflows) until each has n distinct
    indices or ``wall`` passed; the number of distinct indices per peer."""
    seen: List[set] = [set() for _ in peers]
    deadline = time.monotonic() + wall
    while any(len(s) < n for s in seen) and time.monotonic() < deadline:
        for peer, s in zip(peers, seen):
            s.update(m.param_index for m in peer.of("PARAM_VALUE") if m.param_count == n)
            peer.inbox.clear()
        time.sleep(0.005)
    return [len(s) for s in seen]


def test_param_request_list_is_rate_limited_per_peer(clean: Rig) -> None:
    rig = clean
    n = len(rig.fc.param_names())
    refused = rig.ep.stats["param_lists_refused"]
    rig.api.mav.param_request_list_send(1, 1)
    rig.api.mav.param_request_list_send(1, 1)  # while its list is going out: ignored, not restarted
    rig.gcs.mav.param_request_list_send(1, 1)  # another peer: its own list
    assert _list_sizes([rig.api, rig.gcs], n) == [n, n]
    for _ in range(2):  # inside the window: ignored
        rig.api.mav.param_request_list_send(1, 1)
    rig.api.mav.param_request_read_send(1, 1, b"MIS_TAKEOFF_ALT", -1)  # single reads are never limited
    assert rig.api.wait("PARAM_VALUE", lambda m: m.param_id == "MIS_TAKEOFF_ALT").param_count == n
    time.sleep(0.3)
    assert rig.api.of("PARAM_VALUE") == [], "a second full list went out inside the window"
    assert rig.ep.stats["param_lists_refused"] == refused + 3
    lines = [w for w in rig.warnings if "PARAM_REQUEST_LIST" in w]
    assert 1 <= len(lines) < 3 and all("ignored" in w for w in lines), lines  # throttled
    # once the window has passed (aged here rather than waited out) the peer may have the list again
    with rig.ep._param_lock:
        for key in rig.ep._param_list_started:
            rig.ep._param_list_started[key] -= PARAM_LIST_INTERVAL
    rig.api.mav.param_request_list_send(1, 1)
    assert _list_sizes([rig.api], n) == [n]


def test_param_name_without_nul_terminator() -> None:
    assert param_name("BAT1_SMBUS_MODEL") == "BAT1_SMBUS_MODEL"
    assert param_name(b"BAT1_SMBUS_MODEL") == "BAT1_SMBUS_MODEL"
    assert param_name(b"MIS_TAKEOFF_ALT\x00") == "MIS_TAKEOFF_ALT"
    assert param_name(b"ABC\x00junk") == "ABC"
    assert param_name("BAT1_SMBUS_MODELX") == "BAT1_SMBUS_MODEL"  # the field holds 16 characters at most


def test_sixteen_character_names_set_and_read(clean: Rig) -> None:
    rig = clean
    name = "BAT1_SMBUS_MODEL"  # 16 characters: param_id carries no NUL
    assert len(name) == 16 and rig.fc.has_param(name)
    rig.api.mav.param_set_send(1, 1, name.encode(), encode_param(2, True)[0], M.MAV_PARAM_TYPE_INT32)
    echo = rig.api.wait("PARAM_VALUE", lambda m: m.param_id == name)
    assert decode_param(echo.param_value, echo.param_type) == 2 and rig.fc.get_param(name) == 2
    rig.api.clear()
    rig.api.mav.param_request_read_send(1, 1, name.encode(), -1)
    back = rig.api.wait("PARAM_VALUE", lambda m: m.param_id == name)
    assert back.param_index == rig.fc.param_names().index(name)
    assert decode_param(back.param_value, back.param_type) == 2
    rig.api.mav.param_set_send(1, 1, name.encode(), encode_param(0, True)[0], M.MAV_PARAM_TYPE_INT32)
    rig.api.wait("PARAM_VALUE", lambda m: m.param_id == name and decode_param(m.param_value, m.param_type) == 0)
    assert rig.ep.stats["handler_errors"] == 0


def test_malformed_names_are_unknown_parameters(clean: Rig) -> None:
    rig = clean
    before = rig.fc.get_param("MIS_TAKEOFF_ALT")
    rig.api.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALTX", 9.0, M.MAV_PARAM_TYPE_REAL32)  # 16 chars, no such name
    assert "unknown parameter 'MIS_TAKEOFF_ALTX'" in rig.api.wait("STATUSTEXT").text
    rig.api.mav.param_set_send(1, 1, b"\xff\xfe\x01BAD", 9.0, M.MAV_PARAM_TYPE_REAL32)
    text = rig.api.wait("STATUSTEXT").text
    assert text.startswith("unknown parameter") and text.isprintable(), text
    rig.api.mav.param_request_read_send(1, 1, b"\x07\x07\x07", -1)
    text = rig.api.wait("STATUSTEXT").text
    assert text.startswith("unknown parameter") and text.isprintable(), text
    time.sleep(0.2)
    assert rig.api.of("PARAM_VALUE") == [] and rig.fc.get_param("MIS_TAKEOFF_ALT") == before
    assert rig.ep.stats["handler_errors"] == 0
