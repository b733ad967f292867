"""The MAVLink mission protocol of the endpoint: upload (with retries and a timeout), download, clear, current.

Mission protocol (mission_type MISSION; FENCE/RALLY lists are empty and can only be cleared): upload
    MISSION_COUNT -> MISSION_REQUEST_INT ... MISSION_ITEM_INT (or MISSION_ITEM) -> MISSION_ACK. A MISSION_COUNT
    above PX4 SITL's mission storage (``fcu.mission.MAX_MISSION_ITEMS``, 10000; ``mission_max_items`` may only
    lower it) is answered MAV_MISSION_NO_SPACE and nothing is buffered, as mavlink_mission.cpp's
    handle_mission_count does. The expected item is requested again every ``mission_retry`` s of wall time (PX4:
    250 ms); the upload is abandoned, and the slot freed, once ``mission_timeout`` s (PX4's 5 s
    MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT) pass without the next item, counted as PX4 SITL counts it, in
    simulated time (its hrt clock is the lockstep clock), and also in wall time, so that a client paced on the wall
    clock keeps PX4's 5 s at rtf > 1 (:func:`upload_stalled`; while physics is paused, as PX4 frozen in lockstep,
    nothing times out). PX4 then sends STATUSTEXT "Operation timeout" (critical); this endpoint also sends MISSION_ACK
    OPERATION_CANCELLED so the client stops at once, and counts ``stats['mission_timeouts']``. Beyond PX4, which
    restarts its timeout on every message and so lets a client trickling items hold its one upload slot for as
    long as it likes, an upload taking longer than ``mission_timeout + count * mission_item_budget`` s of wall time
    in all is abandoned too ("too slow"). One upload at a time, over all links: while one is in progress, a
    MISSION_COUNT from any other peer is answered MAV_MISSION_DENIED and a STATUSTEXT (PX4 refuses a second
    transfer while busy, with MAV_MISSION_ERROR). Download
    MISSION_REQUEST_LIST -> MISSION_COUNT, MISSION_REQUEST_INT / MISSION_REQUEST -> MISSION_ITEM_INT /
    MISSION_ITEM (frame GLOBAL_RELATIVE_ALT(_INT)); MISSION_CLEAR_ALL; MISSION_SET_CURRENT (0 restarts the
    mission; jumping to another item is not supported and is answered with a STATUSTEXT). Frames accepted:
    GLOBAL(_INT) 0/5, GLOBAL_RELATIVE_ALT(_INT) 3/6, LOCAL_NED 1, LOCAL_ENU 4 (MISSION_ITEM_INT local x/y
    scaled by 1e4 as MAVLink defines), MISSION 2 for RTL. Commands: the flight controller's MissionCommand
    set (NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF);
    anything else is answered MAV_MISSION_UNSUPPORTED.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import List, Tuple

from ..fcu import commands, mission
from ..fcu.mission import MissionItem, MissionItemError
from .codec import GLOBAL_FRAMES, LOCAL_FRAMES, TO_FLOAT_FRAME, TO_INT_FRAME, Addr, M, clamp_int, wire_from_msg
from .transport import Link


@dataclass
class MissionUpload:
    """A mission upload in progress: who sends it, how many items, what came so far and when."""

    link: Link
    addr: Addr
    sysid: int
    compid: int
    count: int
    items: List = field(default_factory=list)
    last_progress: float = 0.0  # wall time of the MISSION_COUNT or the last new item
    last_progress_sim: float = 0.0  # sim time of the same
    last_request: float = 0.0
    deadline: float = math.inf  # wall time by which the whole upload must be in


def upload_stalled(up: MissionUpload, wall: float, sim: float, timeout: float) -> bool:
    """Whether an upload has waited ``timeout`` s for its next item: in sim time, PX4 SITL's clock (under lockstep
    its hrt_absolute_time is the simulator's), and in wall time, the client's, so a fast simulation does not cut
    off a client that answers within PX4's timeout of its own clock.

    :param up: the upload in progress
    :param wall: time.monotonic() now, s
    :param sim: the simulator's time now, s
    :param timeout: s without progress (``mission_timeout``)
    """
    return wall - up.last_progress > timeout and sim - up.last_progress_sim > timeout


class MissionProtocol:
    """MISSION_* messages (a part of MavlinkEndpoint)."""

    # missions -----------------------------------------------------------------------------------------

    def _mission_ack(self, link: Link, addr: Addr, m, result: int, mission_type: int = 0) -> None:
        self._send(link, M.MAVLink_mission_ack_message(m.get_srcSystem(), m.get_srcComponent(), result,
                                                       mission_type), [addr])

    def _on_mission_count(self, link: Link, addr: Addr, m) -> None:
        mtype = getattr(m, "mission_type", 0)
        up = self._upload
        if up is not None and (up.addr != addr or up.link is not link):
            self._refuse_upload(link, addr, m, M.MAV_MISSION_DENIED, "Mission upload busy with another client",
                                f"busy with {up.addr[0]}:{up.addr[1]} (item {len(up.items)}/{up.count})", mtype)
            return
        if mtype != M.MAV_MISSION_TYPE_MISSION:
            self._mission_ack(link, addr, m, M.MAV_MISSION_ACCEPTED if m.count == 0 else M.MAV_MISSION_UNSUPPORTED,
                              mtype)
            return
        limit = min(self.config.mission_max_items, mission.MAX_MISSION_ITEMS)
        if m.count > limit:
            self._upload = None  # a new MISSION_COUNT ends this peer's own earlier upload in any case
            self._refuse_upload(link, addr, m, M.MAV_MISSION_NO_SPACE, f"Mission too long: max {limit} items",
                                f"{m.count} items announced, at most {limit} fit")
            return
        if m.count == 0:
            self._upload = None
            with self.owner.lock:
                self.owner.sim.fc.clear_mission()
            self._mission_ack(link, addr, m, M.MAV_MISSION_ACCEPTED)
            return
        now = time.monotonic()
        count = int(m.count)
        deadline = now + self.config.mission_timeout + count * self.config.mission_item_budget
        self._upload = MissionUpload(link, addr, m.get_srcSystem(), m.get_srcComponent(), count,
                                     last_progress=now, last_progress_sim=self._sim_now(), deadline=deadline)
        self._request_item(self._upload, now)

    def _refuse_upload(self, link: Link, addr: Addr, m, result: int, text: str, reason: str,
                       mission_type: int = 0) -> None:
        """MISSION_ACK ``result`` and the STATUSTEXT ``text`` for a MISSION_COUNT that starts nothing, and a
        throttled log line with ``reason`` (a client may repeat its MISSION_COUNT many times)."""
        self._mission_ack(link, addr, m, result, mission_type)
        self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, text)
        self._warn_throttled(f"mission_count{result}", f"uav_sim_bridge: MAVLink mission upload from "
                                                       f"{addr[0]}:{addr[1]} refused: {reason}")

    def _sim_now(self) -> float:
        """The simulator's time, s: one float read, so the receive thread does not wait for the stepping lock."""
        return float(self.owner.sim.time)

    def _check_upload(self, up: MissionUpload, wall: float) -> None:
        """Repeat the item request of a quiet upload; abandon one that stalled or is overdue (receive thread)."""
        sim = self._sim_now()
        if sim < up.last_progress_sim:
            up.last_progress_sim = sim  # the simulation was reset: its clock restarts, and so does the wait
        if upload_stalled(up, wall, sim, self.config.mission_timeout):
            self._abandon_upload(up, "timed out", "Operation timeout", M.MAV_SEVERITY_CRITICAL)  # PX4's text
        elif wall > up.deadline:
            self._abandon_upload(up, "too slow", "Mission upload too slow")
        elif wall - up.last_request > self.config.mission_retry:
            self._request_item(up, wall)

    def _abandon_upload(self, up: MissionUpload, why: str, text: str, severity: int = M.MAV_SEVERITY_WARNING) -> None:
        self._upload = None
        self._count("mission_timeouts")
        self._log_warn(f"uav_sim_bridge: MAVLink mission upload from {up.addr[0]}:{up.addr[1]} {why} at item "
                       f"{len(up.items)}/{up.count}")
        self._send(up.link, M.MAVLink_mission_ack_message(up.sysid, up.compid, M.MAV_MISSION_OPERATION_CANCELLED, 0),
                   [up.addr])
        self._statustext(up.link, [up.addr], severity, text)

    def _request_item(self, up: MissionUpload, wall: float) -> None:
        up.last_request = wall
        self._send(up.link, M.MAVLink_mission_request_int_message(up.sysid, up.compid, len(up.items), 0), [up.addr])

    def _on_mission_item(self, link: Link, addr: Addr, m) -> None:
        is_int = m.get_msgId() == M.MAVLINK_MSG_ID_MISSION_ITEM_INT
        up = self._upload
        if up is None or up.addr != addr or up.link is not link:
            done = self._last_upload_done
            if done is not None and done[0] == addr and m.seq == done[1] - 1:
                self._mission_ack(link, addr, m, done[2])  # our final ACK got lost: repeat it
            return
        if getattr(m, "mission_type", 0) != M.MAV_MISSION_TYPE_MISSION:
            return
        now = time.monotonic()
        if m.seq != len(up.items):
            if m.seq > len(up.items):
                self._request_item(up, now)  # out of order: ask again for the one we need
            return  # a duplicate of an item we already have
        up.items.append((is_int, m))
        up.last_progress, up.last_progress_sim = now, self._sim_now()
        if len(up.items) < up.count:
            self._request_item(up, now)
            return
        self._upload = None
        result, reason = self._finish_upload(up)
        self._last_upload_done = (addr, up.count, result)
        self._mission_ack(link, addr, m, result)
        if result != M.MAV_MISSION_ACCEPTED:
            self._log_warn(f"uav_sim_bridge: MAVLink mission upload refused: {reason}")
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, reason)
        else:
            self._log_info(f"uav_sim_bridge: MAVLink {reason}")
            self._last_mission_seq = None  # announce MISSION_CURRENT on the next scan

    def _finish_upload(self, up: MissionUpload) -> Tuple[int, str]:
        with self.owner.lock:
            sim = self.owner.sim
            home = sim.fc.home if sim.fc.home is not None else (0.0, 0.0, 0.0)
            items = []
            for seq, (is_int, m) in enumerate(up.items):
                try:
                    items.append(mission.item_from_wire(wire_from_msg(m, is_int), int(m.command),
                                                        sim.origin_geodetic, home))
                except MissionItemError as exc:
                    return exc.result, f"item {seq}: {exc}"
            ok, reason = sim.fc.upload_mission(items)
        return (M.MAV_MISSION_ACCEPTED if ok else M.MAV_MISSION_ERROR), reason

    def _on_mission_request_list(self, link: Link, addr: Addr, m) -> None:
        mtype = getattr(m, "mission_type", 0)
        with self.owner.lock:
            count = len(self.owner.sim.fc.mission_items) if mtype == M.MAV_MISSION_TYPE_MISSION else 0
        self._send(link, M.MAVLink_mission_count_message(m.get_srcSystem(), m.get_srcComponent(), count, mtype),
                   [addr])

    def _on_mission_request(self, link: Link, addr: Addr, m) -> None:
        as_int = m.get_msgId() == M.MAVLINK_MSG_ID_MISSION_REQUEST_INT
        mtype = getattr(m, "mission_type", 0)
        with self.owner.lock:  # a download during an upload is answered from the mission in force
            fc = self.owner.sim.fc
            items = fc.mission_items if mtype == M.MAV_MISSION_TYPE_MISSION else ()
            if not 0 <= m.seq < len(items):
                msg = None
            else:
                msg = self._mission_item_msg(m, m.seq, items[m.seq], m.seq == fc.mission_seq, as_int)
        if msg is None:
            self._mission_ack(link, addr, m, M.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        self._send(link, msg, [addr])

    def _mission_item_msg(self, req, seq: int, it: MissionItem, current: bool, as_int: bool):
        """MISSION_ITEM(_INT) of a stored item: what was uploaded, in the encoding the request asks for."""
        frame, p1, p2, p3, p4, x, y, z = mission.item_to_wire(it)
        ts, tc = req.get_srcSystem(), req.get_srcComponent()
        if as_int:
            frame = TO_INT_FRAME.get(frame, frame)
            scale = 1e7 if frame in GLOBAL_FRAMES else (1e4 if frame in LOCAL_FRAMES else 1.0)
            xi, yi = (clamp_int(v * scale, -2 ** 31, 2 ** 31 - 1) for v in (x, y))
            return M.MAVLink_mission_item_int_message(ts, tc, seq, frame, int(it.command), int(current), 1,
                                                      p1, p2, p3, p4, xi, yi, float(z), 0)
        frame = TO_FLOAT_FRAME.get(frame, frame)
        return M.MAVLink_mission_item_message(ts, tc, seq, frame, int(it.command), int(current), 1,
                                              p1, p2, p3, p4, x, y, float(z), 0)

    def _on_mission_ack(self, link: Link, addr: Addr, m) -> None:
        up = self._upload
        if up is not None and up.addr == addr and up.link is link:
            self._upload = None  # the client cancelled (or failed) its upload
            self._log_warn(f"uav_sim_bridge: MAVLink mission upload ended by the client (MISSION_ACK {m.type})")
        # otherwise: the end of a download, nothing to do

    def _on_mission_clear_all(self, link: Link, addr: Addr, m) -> None:
        mtype = getattr(m, "mission_type", 0)
        if mtype in (M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_ALL):
            with self.owner.lock:
                self.owner.sim.fc.clear_mission()
            self._last_mission_seq = None
        self._mission_ack(link, addr, m, M.MAV_MISSION_ACCEPTED, mtype)

    def _set_mission_current(self, seq_f: float, reset: bool = False) -> Tuple[int, str]:
        """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT: make an item current (-1 = unchanged, reset restarts)."""
        if not math.isfinite(seq_f):
            return commands.MAV_RESULT_DENIED, "mission item number must be finite"
        seq = int(seq_f)
        with self.owner.lock:
            fc = self.owner.sim.fc
            if seq == -1 and not reset:
                return commands.MAV_RESULT_ACCEPTED, "mission item unchanged"
            ok, reason = fc.set_mission_current(0 if reset else seq, self.owner.sim.time)
        self._last_mission_seq = None
        return (commands.MAV_RESULT_ACCEPTED if ok else commands.MAV_RESULT_DENIED), reason

    def _on_mission_set_current(self, link: Link, addr: Addr, m) -> None:
        result, reason = self._set_mission_current(float(m.seq))
        if result != commands.MAV_RESULT_ACCEPTED:
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, reason)
        msg = self._build_requested(M.MAVLINK_MSG_ID_MISSION_CURRENT)
        if msg is not None:
            self._send(link, msg, [addr])
