"""MAVLink v2 endpoint: the simulated vehicle speaks MAVLink over UDP the way PX4 SITL does (pymavlink).

Ground stations (QGroundControl, MAVProxy) and MAVLink SDKs (MAVSDK, pymavlink) connect with their PX4 defaults.
The endpoint shares the one flight controller of the simulator with the mavros-named ROS side: one vehicle
state, one mode, one parameter store, one mission, whichever side commands it.

Links (like PX4 SITL instance 0; every port is configurable, see :class:`MavlinkConfig`):

    name      bound (local) port    streams to            profile   PX4 SITL equivalent
    gcs       127.0.0.1:18570       127.0.0.1:14550       normal    ``mavlink start -u 18570 -r 4000000``
    offboard  127.0.0.1:14580       127.0.0.1:14540       onboard   ``mavlink start -u 14580 -o 14540 -m onboard``

Each link also replies and streams to every address that sends it a valid MAVLink packet (learned peers,
forgotten after ``peer_timeout`` s of silence), so ``udpout:`` clients on any port work too. Nothing binds
beyond 127.0.0.1 unless the caller passes another ``bind`` address.

Identity: system 1, component 1 (MAV_COMP_ID_AUTOPILOT1), MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, MAVLink 2 out
(MAVLink 1 and 2 in).

Streams (rates in Hz of *sim* time, PX4's MAVLINK_MODE_NORMAL / _ONBOARD defaults, ATTITUDE 50 instead of 100
on onboard), each also capped at the same rate in *wall* time so nothing floods at rtf >> 1:

    SYS_STATUS 1/5, ATTITUDE 15/50, ATTITUDE_QUATERNION -/50, LOCAL_POSITION_NED 1/30, GLOBAL_POSITION_INT 5/50,
    GPS_RAW_INT 1/10, HOME_POSITION 0.5/0.5, EXTENDED_SYS_STATE 1/5 (and on every change), ALTITUDE 1/10,
    BATTERY_STATUS 0.5/0.5, MISSION_CURRENT 1/1 (and on every change), MISSION_ITEM_REACHED on every change.

HEARTBEAT goes out at 1 Hz of *wall* clock from the receive thread (and at once on a mode/arming change), so a
GCS never declares the link lost at rtf != 1 or while physics is paused. time_boot_ms / time_usec are sim time.
SET_MESSAGE_INTERVAL (per link, as PX4: interval in us, -1 off, 0 default) and REQUEST_MESSAGE (sent once)
cover every streamed message; REQUEST_MESSAGE also HEARTBEAT and AUTOPILOT_VERSION. (PROTOCOL_VERSION is not in
pymavlink 2.4.50's dialects: MAV_CMD_REQUEST_PROTOCOL_VERSION is UNSUPPORTED and GCSs fall back on the heartbeat.)

Frames: the simulator is ENU/FLU (REP-103); MAVLink is NED/FRD. LOCAL_POSITION_NED = the FCU's estimated
position (``Simulator.estimated_state()``, the pose mavros shows on local_position/pose) converted ENU->NED;
attitudes are ``frames.quat_enu_flu_to_ned_frd`` of the estimated attitude, body rates FLU->FRD.

Accepted (each microservice documents its rules): COMMAND_LONG / COMMAND_INT, SET_MODE, SET_MESSAGE_INTERVAL and
the setpoints (:mod:`.command_handlers`), the parameter protocol (:mod:`.param_protocol`), the mission protocol
(:mod:`.mission_protocol`); TIMESYNC (answered with sim time), HEARTBEAT / SYSTEM_TIME / COMMAND_ACK / RADIO_STATUS
(accepted silently).

Faults: HEARTBEAT and the link timers never wait on a handler. The receive thread sends heartbeats first, then the
parameter-list batches, then sweeps silent peers and checks the mission upload, each on its own: an exception in any
of them, in a message handler or in a stream is counted in ``handler_errors`` (``stats['handler_errors']``) and
logged at most once per ``ERROR_LOG_WINDOW_S`` per kind (with the count held back), and the loop goes on. Per-event
log lines (a new or dropped peer, a parameter set or refusal) are rate-limited per kind too, so a flood of packets
from new ports or of PARAM_SETs cannot grow the log without bound (:class:`~uav_sim_bridge.log_limit.KindLimiter`).

Bad input: every datagram is parsed on its own; garbage, bad CRC, truncated packets count in
``stats['packets_bad']``, valid messages the endpoint does not handle in ``stats['unknown_msgs']``; both are
otherwise ignored. Messages for another target_system / target_component are ignored (``not_for_us``). What one
client can cost is bounded: one mission upload at a time, of at most PX4's item count, within a deadline
(:mod:`.mission_protocol`); one full parameter list per peer and interval (:mod:`.param_protocol`).

Threads: one receive thread (select with a 50 ms timeout) answers requests; the owner's sim loop calls
:meth:`MavlinkEndpoint.tick` after each physics step for the streams (a float comparison when nothing is due).
Every access to the simulator happens under ``owner.lock``. Setpoints from MAVLink are applied at once (they do
not take part in the ROS side's ``~lockstep`` gating).
"""
from __future__ import annotations

import logging
import math
import select
import socket
import threading
import time
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from ..log_limit import KindLimiter
from .codec import MAX_SCAN_PERIOD, MISSION_MSGS, PROFILES, SILENT_MSGS, Addr, M, text_bytes
from .command_handlers import CommandHandlers
from .messages import BUILDERS, STREAM_RATES, StreamBuilders
from .mission_protocol import MissionProtocol, MissionUpload
from .param_protocol import ParamProtocol
from .transport import EndpointOwner, Link, LinkConfig, MavlinkConfig, Stream

ERROR_LOG_WINDOW_S = 5.0  # s of wall time: one line per kind of failure in this window, the rest counted
EVENT_LOG_BURST, EVENT_LOG_WINDOW_S = 5, 10.0  # lines per kind of event (new peer, parameter set) per window (s)


class MavlinkEndpoint(CommandHandlers, ParamProtocol, MissionProtocol, StreamBuilders):
    """The simulated PX4's MAVLink side (see the module docstring).

    :param owner: an :class:`~uav_sim_bridge.mavlink.transport.EndpointOwner` (SimNode, or a test harness around
        :func:`uav_sim_bridge.fcu.commands.execute_command_long`). The endpoint binds and starts its receive thread
        on construction; call :meth:`tick` from the sim loop and :meth:`close` at the end.
    """

    def __init__(self, owner: EndpointOwner, config: Optional[MavlinkConfig] = None,
                 log_info: Optional[Callable[[str], None]] = None,
                 log_warn: Optional[Callable[[str], None]] = None) -> None:
        self.owner = owner
        self.config = config or MavlinkConfig()
        logger = logging.getLogger("uav_sim_bridge.mavlink")
        self._log_info = log_info or logger.info
        self._log_warn = log_warn or logger.warning
        self._throttled: Dict[float, KindLimiter] = {}  # _warn_throttled's limiters, one per period
        self._error_log = KindLimiter(self._log_warn, 1, ERROR_LOG_WINDOW_S)
        self._event_log = KindLimiter(self._log_info, EVENT_LOG_BURST, EVENT_LOG_WINDOW_S)
        self._refusal_log = KindLimiter(self._log_warn, EVENT_LOG_BURST, EVENT_LOG_WINDOW_S)
        self.stats: Dict[str, int] = {k: 0 for k in (
            "packets_ok", "packets_bad", "unknown_msgs", "dropped_setpoints", "setpoints", "commands",
            "not_for_us", "handler_errors", "mission_timeouts", "send_errors", "messages_sent",
            "param_lists_refused")}
        self._stats_lock = threading.Lock()
        self.links: List[Link] = []
        for lc in self.config.links:
            link = self._open_link(lc)
            if link is not None:
                self.links.append(link)
        self._by_sock = {link.sock: link for link in self.links}
        self._scan_period = MAX_SCAN_PERIOD
        self._recompute_scan_period()
        self._next_scan_sim = -math.inf
        self._next_scan_wall = -math.inf
        self._last_hb_key: Optional[Tuple[str, bool]] = None
        self._last_hb_change_wall = -math.inf
        self._last_landed: Optional[int] = None
        self._last_mission_seq: Optional[int] = None
        self._reached_cursor = owner.sim.fc.reached_since(0)[0]
        self._text_cursor = owner.sim.fc.texts_since(0)[0]
        self._upload: Optional[MissionUpload] = None
        self._param_lock = threading.Lock()
        self._param_lists: Dict[Tuple[str, Addr], Tuple[Link, int]] = {}  # PARAM_REQUEST_LIST in progress
        self._param_list_started: Dict[Tuple[str, Addr], float] = {}  # wall time of each peer's last full list
        self._last_upload_done: Optional[Tuple[Addr, int, int]] = None  # (addr, count, result) for a lost ACK
        self._next_heartbeat = 0.0
        self._stop = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="mavlink", daemon=True)
        self.owner.sim.fc.params.add_listener(self._on_param_changed)
        if self.links:
            self._thread.start()
            self._log_info("uav_sim_bridge: MAVLink " + self.describe())

    # --- public -------------------------------------------------------------------------------------------

    def describe(self) -> str:
        """One line per link: where it listens and where it streams."""
        parts = []
        for link in self.links:
            host, port = link.local_address
            to = (f"{link.default_remote[0]}:{link.default_remote[1]}" if link.default_remote else "learned peers")
            parts.append(f"{link.config.name} udp {host}:{port} -> {to} ({link.config.profile})")
        return "; ".join(parts) if parts else "no link bound"

    def local_port(self, name: str) -> int:
        """The UDP port a link actually bound (useful with local_port 0); KeyError if no such link."""
        for link in self.links:
            if link.config.name == name:
                return link.local_address[1]
        raise KeyError(f"no MAVLink link named {name!r} (have {', '.join(l.config.name for l in self.links)})")

    @property
    def handler_errors(self) -> int:
        """Exceptions caught in message handlers, parameter batches, heartbeats, streams and the timers so far (each
        logged once per window of its kind; the loop went on)."""
        with self._stats_lock:
            return self.stats["handler_errors"]

    def tick(self, sim_time: Optional[float] = None) -> None:
        """Send the streams that are due; call after every physics step (cheap when nothing is due)."""
        if self._closed or not self.links:
            return
        if sim_time is None:
            sim_time = self.owner.sim.time
        if sim_time < self._next_scan_sim:
            return
        wall = time.monotonic()
        if wall < self._next_scan_wall:
            return
        self._next_scan_sim = sim_time + self._scan_period
        self._next_scan_wall = wall + self._scan_period * 0.9
        try:
            self._scan(sim_time, wall)
        except Exception as exc:  # never take the sim loop down
            self._failed("streams", exc)

    def close(self) -> None:
        """Stop the receive thread and close the sockets (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self.owner.sim.fc.params.remove_listener(self._on_param_changed)
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for link in self.links:
            try:
                link.sock.close()
            except OSError:
                pass

    def __enter__(self) -> "MavlinkEndpoint":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- sockets ------------------------------------------------------------------------------------------

    def _open_link(self, lc: LinkConfig) -> Optional[Link]:
        if lc.profile not in PROFILES:
            raise ValueError(f"MAVLink link {lc.name}: profile must be one of {PROFILES}, got {lc.profile!r}")
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((self.config.bind, int(lc.local_port)))
        except (OSError, OverflowError) as exc:  # in use, no such address, port out of range
            sock.close()
            self._log_warn(f"uav_sim_bridge: MAVLink link {lc.name} not started: cannot bind "
                           f"{self.config.bind}:{lc.local_port}: {exc}")
            return None
        sock.setblocking(False)
        mav = M.MAVLink(None, srcSystem=self.config.system_id, srcComponent=self.config.component_id)
        col = PROFILES.index(lc.profile)
        streams = {}
        for msgid, rates in STREAM_RATES.items():
            interval = 1.0 / rates[col] if rates[col] > 0.0 else 0.0
            streams[msgid] = Stream(interval, interval)
        remote = (self.config.remote_host, int(lc.remote_port)) if lc.remote_port > 0 else None
        return Link(lc, sock, mav, streams, remote)

    def _destinations(self, link: Link) -> List[Addr]:
        with link.lock:
            out = [] if link.default_remote is None else [link.default_remote]
            out.extend(a for a in link.peers if a != link.default_remote)
        return out

    def _send(self, link: Link, msg, addrs: Optional[Sequence[Addr]] = None) -> None:
        """Pack msg with the link's sequence number and send it to addrs (default: all its destinations)."""
        if addrs is None:
            addrs = self._destinations(link)
        if not addrs:
            return
        with link.lock:
            buf = msg.pack(link.mav)
            link.mav.seq = (link.mav.seq + 1) % 256
            for addr in addrs:
                try:
                    link.sock.sendto(buf, addr)
                    self._count("messages_sent")
                except OSError as exc:
                    self._count("send_errors")
                    self._warn_throttled("send", f"uav_sim_bridge: MAVLink send to {addr} failed: {exc}")

    def _count(self, key: str, n: int = 1) -> None:
        with self._stats_lock:
            self.stats[key] += n

    def _warn_throttled(self, key: str, text: str, period: float = 5.0) -> None:
        """One warning of ``key`` per ``period`` s of wall time; the next one let through counts those held back."""
        limiter = self._throttled.get(period)
        if limiter is None:
            limiter = self._throttled.setdefault(period, KindLimiter(self._log_warn, 1, period))
        limiter.log(key, text)

    def _failed(self, kind: str, exc: BaseException) -> None:
        """An exception caught in ``kind`` (a handler, a batch, a stream): counted, logged once per window."""
        self._count("handler_errors")
        self._error_log.log(kind, f"uav_sim_bridge: MAVLink {kind} failed: {exc!r} "
                                  f"({self.stats['handler_errors']} handler errors so far)")

    def _guarded(self, kind: str, fn: Callable, *args) -> None:
        """fn(*args); an exception is :meth:`_failed`, so the caller's loop goes on."""
        try:
            fn(*args)
        except Exception as exc:
            self._failed(kind, exc)

    # --- receive thread -----------------------------------------------------------------------------------

    def _run(self) -> None:
        socks = [link.sock for link in self.links]
        while not self._stop.is_set():
            try:
                readable, _, _ = select.select(socks, [], [], 0.01 if self._param_lists else 0.05)
            except (OSError, ValueError):
                if self._stop.is_set():
                    break
                time.sleep(0.05)
                continue
            for sock in readable:
                link = self._by_sock[sock]
                for _ in range(256):
                    try:
                        data, addr = sock.recvfrom(65535)
                    except (BlockingIOError, InterruptedError):
                        break
                    except OSError:
                        break  # e.g. an ICMP error reported on the socket; nothing to read
                    self._guarded("datagram", self._handle_datagram, link, data, addr[:2])
            self._guarded("periodic", self._periodic, time.monotonic())

    def _handle_datagram(self, link: Link, data: bytes, addr: Addr) -> None:
        parser = M.MAVLink(None)
        parser.robust_parsing = True
        bad = False
        try:
            msgs = parser.parse_buffer(data) or []
        except Exception:
            msgs, bad = [], True
        if parser.buf_len() > 0:
            bad = True  # a truncated packet at the end of the datagram
        for m in msgs:
            msgid = m.get_msgId()
            if msgid == M.MAVLINK_MSG_ID_BAD_DATA:
                bad = True
                continue
            if msgid == M.MAVLINK_MSG_ID_UNKNOWN:
                self._count("unknown_msgs")  # an id this dialect does not know (its CRC cannot be checked)
                continue
            self._count("packets_ok")
            self._learn(link, addr)
            self._guarded(f"{m.get_type()} handler", self._dispatch, link, addr, m)
        if bad:
            self._count("packets_bad")
            self._warn_throttled("bad", f"uav_sim_bridge: MAVLink: malformed packet(s) from {addr[0]}:{addr[1]} "
                                        f"ignored ({self.stats['packets_bad']} so far)")

    def _learn(self, link: Link, addr: Addr) -> None:
        now = time.monotonic()
        with link.lock:
            if addr not in link.peers and len(link.peers) >= self.config.max_peers:
                oldest = min(link.peers, key=link.peers.get)
                del link.peers[oldest]
            new = addr not in link.peers
            link.peers[addr] = now
        if new:
            self._event_log.log(f"new peer {link.config.name}",
                                f"uav_sim_bridge: MAVLink {link.config.name}: peer {addr[0]}:{addr[1]}")

    def _periodic(self, wall: float) -> None:
        """The receive thread's timers, heartbeats first; each part guarded, so none can stop another."""
        if wall >= self._next_heartbeat:
            self._next_heartbeat = wall + self.config.heartbeat_period
            self._send_heartbeats()
        if self._param_lists:
            self._guarded("parameter list batch", self._send_param_batch)
        self._guarded("peer sweep", self._expire_peers, wall)
        up = self._upload
        if up is not None:
            self._guarded("mission upload timer", self._check_upload, up, wall)

    def _expire_peers(self, wall: float) -> None:
        """Forget the peers silent for ``peer_timeout`` s."""
        with_lock_expired = []
        for link in self.links:
            with link.lock:
                for addr, heard in list(link.peers.items()):
                    if wall - heard > self.config.peer_timeout:
                        del link.peers[addr]
                        with_lock_expired.append((link, addr))
        for link, addr in with_lock_expired:
            self._event_log.log(f"peer dropped {link.config.name}", f"uav_sim_bridge: MAVLink {link.config.name}: "
                                                                   f"peer {addr[0]}:{addr[1]} silent, dropped")

    # --- dispatch -----------------------------------------------------------------------------------------

    def _for_us(self, m) -> bool:
        ts = getattr(m, "target_system", 0)
        tc = getattr(m, "target_component", 0)
        comps = (0, self.config.component_id)
        if m.get_msgId() in MISSION_MSGS:
            comps += (M.MAV_COMP_ID_MISSIONPLANNER,)  # PX4's mission manager answers that one too
        if ts not in (0, self.config.system_id) or tc not in comps:
            self._count("not_for_us")
            return False
        return True

    def _dispatch(self, link: Link, addr: Addr, m) -> None:
        msgid = m.get_msgId()
        handler = _HANDLERS.get(msgid)
        if handler is None:
            if msgid not in SILENT_MSGS:
                self._count("unknown_msgs")
            return
        if msgid != M.MAVLINK_MSG_ID_TIMESYNC and not self._for_us(m):
            return
        handler(self, link, addr, m)

    # --- misc messages ------------------------------------------------------------------------------------

    def _on_heartbeat(self, link: Link, addr: Addr, m) -> None:
        """A ground station's HEARTBEAT (MAV_TYPE_GCS) keeps PX4's GCS link (NAV_DLL_ACT, COM_DL_LOSS_T) and this
        link's STATUSTEXT alive; other senders' (mavros, MAVSDK as a companion) do not."""
        if m.type != M.MAV_TYPE_GCS:
            return
        link.gcs_heard = time.monotonic()
        with self.owner.lock:
            self.owner.sim.fc.gcs_heartbeat(self.owner.sim.time)

    def _on_timesync(self, link: Link, addr: Addr, m) -> None:
        if m.tc1 != 0:
            return  # an answer to somebody's request, not a request
        with self.owner.lock:
            now_ns = int(self.owner.sim.time * 1e9)
        self._send(link, M.MAVLink_timesync_message(now_ns, m.ts1, m.get_srcSystem(), m.get_srcComponent()),
                   [addr])

    def _statustext(self, link: Link, addrs: Optional[Sequence[Addr]], severity: int, text: str) -> None:
        self._send(link, M.MAVLink_statustext_message(severity, text_bytes(text, 50), 0, 0), addrs)

    def _send_texts(self, texts: Sequence[Tuple[int, str]], wall: float) -> None:
        """PX4's own STATUSTEXTs, on the links where a GCS is connected (as PX4's STATUSTEXT stream sends them)."""
        for link in self.links:
            if link.gcs_connected(wall):
                for severity, text in texts:
                    self._statustext(link, None, severity, text)

    # --- streams ------------------------------------------------------------------------------------------

    def _send_heartbeats(self) -> None:
        """HEARTBEAT on every link; a failure (building it, or on one link) is counted and the rest still go."""
        try:
            with self.owner.lock:
                msg = self._heartbeat()
        except Exception as exc:
            self._failed("heartbeat", exc)
            return
        for link in self.links:
            self._guarded(f"heartbeat on {link.config.name}", self._send, link, msg)

    def _scan(self, sim_time: float, wall: float) -> None:
        """One pass over the streams: those due now, and what goes out on a change (a heartbeat on a mode or
        arming change, EXTENDED_SYS_STATE, MISSION_CURRENT, MISSION_ITEM_REACHED, PX4's STATUSTEXTs)."""
        due = self._due_streams(sim_time, wall)
        fc = self.owner.sim.fc
        with self.owner.lock:
            self._reached_cursor, reached = fc.reached_since(self._reached_cursor)
            heartbeat = self._heartbeat_on_change(wall)
            extra = self._changed_state_messages()
            reached_msgs = [M.MAVLink_mission_item_reached_message(seq) for seq in reached]
            self._text_cursor, texts = fc.texts_since(self._text_cursor)
            if not due and not extra and heartbeat is None and not reached_msgs and not texts:
                return
            wanted = {msgid for _, msgid in due} | set(extra)
            built = {msgid: self._build(msgid) for msgid in wanted}
        if texts:
            self._send_texts(texts, wall)
        for link in self.links:
            if heartbeat is not None:
                self._send(link, heartbeat)
            for msg in reached_msgs:
                self._send(link, msg)
            for msgid in extra:
                if built[msgid] is not None:
                    self._send(link, built[msgid])
        for link, msgid in due:
            if msgid not in extra and built[msgid] is not None:
                self._send(link, built[msgid])

    @staticmethod
    def _due_streams_of(link: Link, sim_time: float, wall: float) -> List[Tuple[Link, int]]:
        """The streams of one link due now (by sim time and, at 0.9 of the interval, by wall time), rescheduled."""
        due: List[Tuple[Link, int]] = []
        for msgid, st in link.streams.items():
            if st.interval > 0.0 and sim_time >= st.next_sim and wall >= st.next_wall:
                due.append((link, msgid))
                st.next_sim += st.interval
                if st.next_sim <= sim_time:  # fallen behind (a paused or slow loop): no burst to catch up
                    st.next_sim = sim_time + st.interval
                st.next_wall = wall + st.interval * 0.9
        return due

    def _due_streams(self, sim_time: float, wall: float) -> List[Tuple[Link, int]]:
        """Every link's streams due now, link by link."""
        return [entry for link in self.links for entry in self._due_streams_of(link, sim_time, wall)]

    def _heartbeat_on_change(self, wall: float):
        """A HEARTBEAT to send at once for a mode, arming or failsafe change (at most one per 20 ms wall), else None;
        call under the lock."""
        fc = self.owner.sim.fc
        hb_key = (fc.mode, fc.armed, fc.failsafe_active)
        if hb_key == self._last_hb_key:
            return None
        if self._last_hb_key is None:  # the first scan: the regular heartbeats announce the state
            self._last_hb_key = hb_key
            return None
        if wall - self._last_hb_change_wall < 0.02:
            return None
        self._last_hb_change_wall = wall
        self._last_hb_key = hb_key
        return self._heartbeat()

    def _changed_state_messages(self) -> List[int]:
        """The ids of the messages PX4 sends on a change of landed state or of the current mission item; call under
        the lock."""
        fc = self.owner.sim.fc
        extra: List[int] = []
        landed = int(fc.landed_state)
        if landed != self._last_landed:
            self._last_landed = landed
            extra.append(M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE)
        if fc.mission_seq != self._last_mission_seq:
            self._last_mission_seq = fc.mission_seq
            extra.append(M.MAVLINK_MSG_ID_MISSION_CURRENT)
        return extra

    def _build_requested(self, msgid_f: float):
        """One message for REQUEST_MESSAGE (None if it cannot be requested)."""
        if not math.isfinite(msgid_f):
            return None
        msgid = int(msgid_f)
        if msgid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return self._autopilot_version()
        with self.owner.lock:
            if msgid == M.MAVLINK_MSG_ID_HEARTBEAT:
                return self._heartbeat()
            if msgid not in STREAM_RATES:
                return None
            return self._build(msgid)

    def _build(self, msgid: int):
        """A streamed message from the current state (call under the lock); None if it cannot be built now."""
        builder = BUILDERS[msgid]
        try:
            return builder(self)
        except Exception as exc:  # e.g. a NaN state after a crash: that message is skipped, the others go
            self._failed(f"message {msgid} builder", exc)
            return None


_HANDLERS: Dict[int, Callable] = {
    M.MAVLINK_MSG_ID_COMMAND_LONG: MavlinkEndpoint._on_command_long,
    M.MAVLINK_MSG_ID_COMMAND_INT: MavlinkEndpoint._on_command_int,
    M.MAVLINK_MSG_ID_SET_MODE: MavlinkEndpoint._on_set_mode,
    M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: MavlinkEndpoint._on_set_position_target,
    M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT: MavlinkEndpoint._on_set_position_target_global,
    M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET: MavlinkEndpoint._on_set_attitude_target,
    M.MAVLINK_MSG_ID_MANUAL_CONTROL: MavlinkEndpoint._on_manual_control,
    M.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: MavlinkEndpoint._on_param_request_list,
    M.MAVLINK_MSG_ID_PARAM_REQUEST_READ: MavlinkEndpoint._on_param_request_read,
    M.MAVLINK_MSG_ID_PARAM_SET: MavlinkEndpoint._on_param_set,
    M.MAVLINK_MSG_ID_MISSION_COUNT: MavlinkEndpoint._on_mission_count,
    M.MAVLINK_MSG_ID_MISSION_ITEM_INT: MavlinkEndpoint._on_mission_item,
    M.MAVLINK_MSG_ID_MISSION_ITEM: MavlinkEndpoint._on_mission_item,
    M.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: MavlinkEndpoint._on_mission_request_list,
    M.MAVLINK_MSG_ID_MISSION_REQUEST_INT: MavlinkEndpoint._on_mission_request,
    M.MAVLINK_MSG_ID_MISSION_REQUEST: MavlinkEndpoint._on_mission_request,
    M.MAVLINK_MSG_ID_MISSION_ACK: MavlinkEndpoint._on_mission_ack,
    M.MAVLINK_MSG_ID_MISSION_CLEAR_ALL: MavlinkEndpoint._on_mission_clear_all,
    M.MAVLINK_MSG_ID_MISSION_SET_CURRENT: MavlinkEndpoint._on_mission_set_current,
    M.MAVLINK_MSG_ID_TIMESYNC: MavlinkEndpoint._on_timesync,
    M.MAVLINK_MSG_ID_HEARTBEAT: MavlinkEndpoint._on_heartbeat,
}
