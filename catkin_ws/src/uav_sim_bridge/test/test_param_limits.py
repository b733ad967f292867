"""Parameter values beyond their type, failing handlers and floods: nothing wedges the MAVLink side or grows a log;
the mavros side refuses the same values and mirrors to the parameter server off the simulator's lock. No ROS master.

A real Simulator (no cameras, not stepped) behind a real endpoint on loopback, pymavlink as the client; the mavros
plugin is driven by calling its handlers with request objects, the master replaced by a dict. Every wait is a
bounded wall-clock loop.
"""
from __future__ import annotations

import os
import socket
import struct
import threading
import time
from contextlib import closing
from types import SimpleNamespace
from typing import Callable, Dict, Iterator, List, Optional

os.environ.setdefault("MAVLINK20", "1")  # before pymavlink.mavutil picks its dialect

import pytest  # noqa: E402
import rospy  # noqa: E402
from mavros_msgs.msg import ParamValue  # noqa: E402
from pymavlink.dialects.v20 import common as M  # noqa: E402

from uav_sim_bridge import mavros_param  # noqa: E402
from uav_sim_bridge.fcu.params import INT32_MAX, INT32_MIN, ParamStore, check_type  # noqa: E402
from uav_sim_bridge.mavlink import LinkConfig, MavlinkConfig, MavlinkEndpoint, decode_param  # noqa: E402
from uav_sim_bridge.mavlink import endpoint as endpoint_module  # noqa: E402
from uav_sim_bridge.mavlink.codec import INT_PARAM_TYPES  # noqa: E402
from uav_sim_bridge.sim_core import SimConfig, Simulator  # noqa: E402

from test_mavlink_endpoint import Client, Owner, free_udp_port  # noqa: E402  (the endpoint tests' rig parts)

WALL = 10.0  # s: the longest any single wait here may take
OPEN_INT = "CAL_ACC0_ID"  # an INT32 with no min / max in PX4's reference
OPEN_FLOAT = "BAT1_A_PER_V"  # a FLOAT with no min / max
HEARTBEAT_PERIOD = 0.1  # s (wall), so that "heartbeats keep coming" is a short wait
PARAM_LIST_INTERVAL = 0.3  # s between two full lists to one peer


def wait_until(cond: Callable[[], bool], what: str, wall: float = WALL) -> None:
    deadline = time.monotonic() + wall
    while not cond():
        assert time.monotonic() < deadline, f"no {what} within {wall} s"
        time.sleep(0.005)


def wait_msg(client: Client, type_: str, pred: Callable[[object], bool] = lambda m: True, what: str = ""):
    box: List[object] = []

    def got() -> bool:
        client.drain()
        m = client.take(type_, pred)
        if m is not None:
            box.append(m)
        return bool(box)
    wait_until(got, what or type_)
    return box[0]


def int32_bits(value: int, fmt: str) -> float:
    """The float whose bytes carry ``value`` as struct format ``fmt`` (MAVLink's bytewise integer encoding)."""
    return struct.unpack("<f", struct.pack(fmt, value).ljust(4, b"\0"))[0]


class Rig:
    """The endpoint on two links; ``api`` on the offboard one; warnings and info lines kept."""

    def __init__(self) -> None:
        self.sim = Simulator(SimConfig(cameras=()))
        self.owner = Owner(self.sim)
        self.warnings: List[str] = []
        self.infos: List[str] = []
        api_port, gcs_port = free_udp_port(), free_udp_port()
        cfg = MavlinkConfig(links=(LinkConfig("gcs", 0, gcs_port, "normal"),
                                   LinkConfig("offboard", 0, api_port, "onboard")),
                            heartbeat_period=HEARTBEAT_PERIOD, param_list_interval=PARAM_LIST_INTERVAL)
        self.ep = MavlinkEndpoint(self.owner, cfg, log_info=self.infos.append, log_warn=self.warnings.append)
        self.api = Client(f"udpin:127.0.0.1:{api_port}")
        wait_msg(self.api, "HEARTBEAT", what="a first heartbeat")  # a udpin client answers whoever it last heard

    @property
    def fc(self):
        return self.sim.fc

    def heartbeats_keep_coming(self, n: int = 3) -> None:
        self.api.drain()
        before = self.api.counts["HEARTBEAT"]
        wait_until(lambda: self.api.drain() or self.api.counts["HEARTBEAT"] >= before + n, f"{n} more heartbeats")

    def full_list(self, expect: Optional[int] = None) -> Dict[int, object]:
        """PARAM_REQUEST_LIST answered: param_index -> PARAM_VALUE, once ``expect`` (default: all) came and the
        endpoint has finished the list."""
        got: Dict[int, object] = {}
        expect = self.fc.params.count() if expect is None else expect
        time.sleep(PARAM_LIST_INTERVAL)  # the previous test's list is older than the per-peer interval
        self.api.inbox.clear()
        self.api.conn.mav.param_request_list_send(1, 1)

        def all_in() -> bool:
            self.api.drain()
            while (m := self.api.take("PARAM_VALUE")) is not None:
                got[m.param_index] = m
            return len(got) >= expect and not self.ep._param_lists
        wait_until(all_in, f"{expect} values of the parameter list", wall=20.0)
        return got

    def close(self) -> None:
        self.api.close()
        self.ep.close()
        self.sim.close()


@pytest.fixture(scope="module")
def rig() -> Iterator[Rig]:
    with closing(Rig()) as r:
        yield r


@pytest.fixture
def clean(rig: Rig) -> Rig:
    """The rig with nothing left in the inbox or the logs from the test before."""
    rig.api.drain()
    for kept in (rig.api.inbox, rig.warnings, rig.infos):
        kept.clear()
    return rig


# --- the store ----------------------------------------------------------------------------------------------

def test_store_refuses_values_beyond_the_type_and_keeps_the_old_one() -> None:
    store = ParamStore()
    old = store.get(OPEN_INT)
    assert store.spec(OPEN_INT).is_int and store.spec(OPEN_INT).maximum == float("inf")
    for bad in (3e9, 2 ** 40, INT32_MAX + 1, INT32_MIN - 1, -3e9, float(2 ** 63), 2 ** 2000):
        ok, reason = store.set(OPEN_INT, bad)
        assert not ok and "beyond INT32" in reason and len(reason) <= 50, (bad, reason)  # fits a STATUSTEXT
        assert store.get(OPEN_INT) == old
        assert not store.set(OPEN_INT, bad, check_range=False)[0], "a startup `param set` cannot exceed INT32"
    for good in (INT32_MAX, INT32_MIN, float(INT32_MAX), 7):
        assert store.set(OPEN_INT, good)[0] and store.get(OPEN_INT) == int(good)
    for bad in (1e39, -3.5e38, float("inf"), float("nan"), 2 ** 200):
        assert not store.set(OPEN_FLOAT, bad)[0], bad
    assert store.set(OPEN_FLOAT, 3.4e38)[0] and store.get(OPEN_FLOAT) == 3.4e38
    assert check_type(store.spec(OPEN_INT), 2 ** 53 + 1)[0] is None  # exact: not rounded into range first


def test_a_listener_that_raises_neither_undoes_nor_fails_the_set() -> None:
    store = ParamStore()
    heard = []

    def broken(name, value):
        raise RuntimeError("listener bug")
    store.add_listener(broken)
    store.add_listener(lambda name, value: heard.append((name, value)))
    ok, reason = store.set(OPEN_INT, 12)
    assert ok, reason
    assert store.get(OPEN_INT) == 12 and heard == [(OPEN_INT, 12)] and store.listener_errors == 1


# --- MAVLink --------------------------------------------------------------------------------------------------

def test_param_set_beyond_int32_is_refused_and_the_list_and_heartbeats_go_on(clean: Rig) -> None:
    rig = clean
    old = rig.fc.get_param(OPEN_INT)
    rig.api.conn.mav.param_set_send(1, 1, OPEN_INT.encode(), 3e9, M.MAV_PARAM_TYPE_REAL32)
    echo = wait_msg(rig.api, "PARAM_VALUE", lambda m: m.param_id == OPEN_INT, "the refusal's PARAM_VALUE")
    assert echo.param_type == M.MAV_PARAM_TYPE_INT32 and decode_param(echo.param_value, echo.param_type) == old
    text = wait_msg(rig.api, "STATUSTEXT", lambda m: OPEN_INT in m.text, "the refusal's STATUSTEXT")
    assert text.severity == M.MAV_SEVERITY_WARNING and "beyond INT32" in text.text
    assert rig.fc.get_param(OPEN_INT) == old
    # UINT32 3e9 bytewise: within its wire type, beyond the parameter's
    rig.api.conn.mav.param_set_send(1, 1, OPEN_INT.encode(), int32_bits(3_000_000_000, "<I"),
                                    M.MAV_PARAM_TYPE_UINT32)
    echo = wait_msg(rig.api, "PARAM_VALUE", lambda m: m.param_id == OPEN_INT, "the refusal's PARAM_VALUE")
    assert decode_param(echo.param_value, echo.param_type) == old and rig.fc.get_param(OPEN_INT) == old
    assert "<I" in INT_PARAM_TYPES.values()
    got = rig.full_list()
    names = rig.fc.param_names()
    assert sorted(got) == list(range(len(names)))
    assert decode_param(got[names.index(OPEN_INT)].param_value, M.MAV_PARAM_TYPE_INT32) == old
    rig.heartbeats_keep_coming()
    assert rig.ep.handler_errors == 0


def test_a_value_that_cannot_be_encoded_costs_one_parameter_not_the_list(clean: Rig, monkeypatch) -> None:
    rig = clean
    monkeypatch.setitem(rig.fc.params._values, OPEN_INT, 3_000_000_000)  # as the store once let in
    before = rig.ep.handler_errors
    names = rig.fc.param_names()
    missing = names.index(OPEN_INT)
    got = rig.full_list(expect=len(names) - 1)
    assert sorted(got) == [i for i in range(len(names)) if i != missing]
    assert rig.ep.handler_errors == before + 1
    assert sum(f"PARAM_VALUE of {OPEN_INT}" in w for w in rig.warnings) == 1, rig.warnings
    rig.heartbeats_keep_coming()


def test_a_raising_handler_is_counted_logged_once_and_heartbeats_go_on(clean: Rig, monkeypatch) -> None:
    rig = clean

    def broken(self, link, addr, m):
        raise RuntimeError("handler bug")
    monkeypatch.setitem(endpoint_module._HANDLERS, M.MAVLINK_MSG_ID_TIMESYNC, broken)
    before = rig.ep.handler_errors
    for _ in range(20):
        rig.api.conn.mav.timesync_send(0, 1)
    wait_until(lambda: rig.ep.handler_errors >= before + 20, "20 counted handler errors")
    assert rig.ep.stats["handler_errors"] == rig.ep.handler_errors == before + 20
    assert sum("TIMESYNC handler failed" in w for w in rig.warnings) == 1, rig.warnings
    rig.heartbeats_keep_coming()


def test_a_failing_param_batch_does_not_stop_heartbeats(clean: Rig, monkeypatch) -> None:
    rig = clean

    def broken() -> None:
        raise RuntimeError("batch bug")
    monkeypatch.setattr(rig.ep, "_send_param_batch", broken)
    before = rig.ep.handler_errors
    time.sleep(PARAM_LIST_INTERVAL)
    rig.api.conn.mav.param_request_list_send(1, 1)
    wait_until(lambda: rig.ep.handler_errors > before + 3, "failing batches")
    rig.heartbeats_keep_coming()
    assert sum("parameter list batch failed" in w for w in rig.warnings) == 1, rig.warnings
    monkeypatch.undo()
    wait_until(lambda: not rig.ep._param_lists, "the list, once the batches work again", wall=20.0)


def test_param_set_and_new_peer_floods_do_not_grow_the_log(clean: Rig) -> None:
    rig = clean
    for i in range(40):
        rig.api.conn.mav.param_set_send(1, 1, OPEN_INT.encode(), 3e9 + i, M.MAV_PARAM_TYPE_REAL32)
    for i in range(40):
        rig.api.conn.mav.param_set_send(1, 1, OPEN_INT.encode(), int32_bits(i, "<i"), M.MAV_PARAM_TYPE_INT32)
    wait_until(lambda: rig.fc.get_param(OPEN_INT) == 39, "the last accepted set")
    assert 1 <= sum("PARAM_SET refused" in w for w in rig.warnings) <= endpoint_module.EVENT_LOG_BURST
    assert 1 <= sum("MAVLink param" in line for line in rig.infos) <= endpoint_module.EVENT_LOG_BURST
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(20)]
    try:
        packet = M.MAVLink(None, srcSystem=250, srcComponent=1).heartbeat_encode(
            M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(M.MAVLink(None))
        before = rig.ep.stats["packets_ok"]
        for s in socks:
            s.sendto(packet, ("127.0.0.1", rig.ep.local_port("offboard")))
        wait_until(lambda: rig.ep.stats["packets_ok"] >= before + len(socks), "every new peer's packet")
    finally:
        for s in socks:
            s.close()
    assert 1 <= sum(": peer 127.0.0.1:" in line for line in rig.infos) <= endpoint_module.EVENT_LOG_BURST
    rig.heartbeats_keep_coming()


# --- mavros ---------------------------------------------------------------------------------------------------

class OwnedLock:
    """A re-entrant lock that knows whether the calling thread holds it."""

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._owner: Optional[int] = None
        self._depth = 0

    def __enter__(self) -> "OwnedLock":
        self._lock.acquire()
        self._owner, self._depth = threading.get_ident(), self._depth + 1
        return self

    def __exit__(self, *exc) -> None:
        self._depth -= 1
        if self._depth == 0:
            self._owner = None
        self._lock.release()

    def held_here(self) -> bool:
        return self._owner == threading.get_ident()


class FakeMaster:
    """rospy.set_param's stand-in: a dict, and every call made while the caller held the simulator's lock."""

    def __init__(self, lock: OwnedLock) -> None:
        self.lock = lock
        self.values: Dict[str, object] = {}
        self.under_lock: List[str] = []
        self.calls = 0
        self.fail_next = 0

    def set_param(self, key: str, value) -> None:
        self.calls += 1
        if self.lock.held_here():
            self.under_lock.append(key)
        if self.fail_next:
            self.fail_next -= 1
            raise ConnectionRefusedError("master gone")
        if isinstance(value, dict):
            for k in [k for k in self.values if k.startswith(key + "/")]:
                del self.values[k]
            self.values.update({f"{key}/{n}": v for n, v in value.items()})
        else:
            self.values[key] = value


class Plugin:
    """MavrosParamPlugin on a fresh store, its master a FakeMaster, its publisher a list."""

    def __init__(self, monkeypatch) -> None:
        rospy.rostime.set_rostime_initialized(True)  # Param messages are stamped; no node is needed for that
        self.lock = OwnedLock()
        self.master = FakeMaster(self.lock)
        monkeypatch.setattr(rospy, "set_param", self.master.set_param)  # whatever path reaches the master
        self.store = ParamStore()
        self.logged: List[tuple] = []
        mirror = mavros_param.ParamMirror(log_warn=lambda line: self.logged.append(("mirror", False, line)),
                                          retry_s=0.01)
        self.p = mavros_param.MavrosParamPlugin(self.store, self.lock, "/mavros",
                                                lambda *a: self.logged.append(a), mirror=mirror)
        self.published: List[object] = []
        self.p.pub_value = SimpleNamespace(publish=self.published.append)

    def set(self, name: str, integer: int = 0, real: float = 0.0):
        return self.p._mirrored(self.p._srv_set)(SimpleNamespace(param_id=name,
                                                                 value=ParamValue(integer=integer, real=real)))

    def close(self) -> None:
        self.p.close()
        for s in self.p.services:
            s.shutdown()


@pytest.fixture
def plugin(monkeypatch) -> Iterator[Plugin]:
    pl = Plugin(monkeypatch)
    try:
        yield pl
    finally:
        pl.close()


def test_mavros_param_set_refuses_values_beyond_the_type(plugin: Plugin) -> None:
    old = plugin.store.get(OPEN_INT)
    for integer, real in ((2 ** 40, 0.0), (INT32_MAX + 1, 0.0), (0, 3e9), (0, float("nan"))):
        res = plugin.set(OPEN_INT, integer, real)
        assert not res.success and res.value.integer == old and plugin.store.get(OPEN_INT) == old, (integer, real)
    res = plugin.set(OPEN_FLOAT, real=1e39)
    assert not res.success and plugin.store.get(OPEN_FLOAT) == res.value.real != 1e39
    res = plugin.set(OPEN_INT, INT32_MAX)
    assert res.success and res.value.integer == INT32_MAX == plugin.store.get(OPEN_INT)
    assert plugin.master.values[f"/mavros/param/{OPEN_INT}"] == INT32_MAX  # on the server when set answered
    assert any(not ok and "beyond INT32" in reason for what, ok, reason in plugin.logged if what == "param/set")


def test_mirroring_never_calls_the_master_under_the_lock(plugin: Plugin) -> None:
    plugin.p.pull()
    assert plugin.master.values[f"/mavros/param/{OPEN_INT}"] == plugin.store.get(OPEN_INT)
    with plugin.lock:  # as the MAVLink thread and the pipelined gate set values: the lock held around the change
        for v in range(30):
            assert plugin.store.set(OPEN_INT, v)[0]
        assert plugin.store.set("MIS_TAKEOFF_ALT", 4.5)[0]
        plugin.p._srv_pull(SimpleNamespace())  # the at-gate part of param/pull
        assert plugin.store.set(OPEN_INT, 99)[0]
        time.sleep(0.05)  # the mirror thread works meanwhile, without the lock
    assert plugin.p.mirror.flush(WALL)
    assert plugin.master.under_lock == []
    assert plugin.master.values[f"/mavros/param/{OPEN_INT}"] == 99
    assert plugin.master.values["/mavros/param/MIS_TAKEOFF_ALT"] == 4.5
    assert {k.rsplit("/", 1)[1]: v for k, v in plugin.master.values.items()} == dict(plugin.store.values)
    assert len(plugin.published) >= 2 * plugin.store.count()  # param_value: both pulls, and each change


def test_mirror_retries_a_failed_value_until_a_newer_one_replaces_it(plugin: Plugin) -> None:
    plugin.master.fail_next = 3
    assert plugin.set("MIS_TAKEOFF_ALT", real=6.0).success
    assert plugin.p.mirror.flush(WALL) and plugin.p.mirror.failures == 3
    assert plugin.master.values["/mavros/param/MIS_TAKEOFF_ALT"] == 6.0
    assert sum(what == "mirror" for what, _, _ in plugin.logged) == 1  # rate-limited: one line for the three


def test_mavros_set_flood_logs_a_bounded_number_of_lines(plugin: Plugin) -> None:
    for i in range(50):
        plugin.p._srv_set(SimpleNamespace(param_id=OPEN_INT, value=ParamValue(integer=2 ** 40 + i, real=0.0)))
        plugin.p._srv_set(SimpleNamespace(param_id="NO_SUCH_PARAM", value=ParamValue(integer=1, real=0.0)))
    refused = [r for what, ok, r in plugin.logged if what == "param/set" and not ok]
    assert 1 <= len(refused) <= mavros_param.LOG_BURST
