"""The MAVLink parameter protocol of the endpoint on the FCU's PX4 parameter store (paced list, read, set).

Parameter protocol: PARAM_REQUEST_LIST (every PARAM_VALUE with param_count / param_index, index = position
    in the sorted names), PARAM_REQUEST_READ (by id, or by index when param_index >= 0), PARAM_SET (->
    PARAM_VALUE echo with the value now in force, plus a STATUSTEXT when refused). The store is the
    flight controller's, so mavros' param/get|set see the same values. Encoding as PX4
    (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE): integer parameters are MAV_PARAM_TYPE_INT32 with the
    int32 bytes copied into the float field (``struct.pack('<i')`` read back as ``'<f'``), floats are
    MAV_PARAM_TYPE_REAL32. A PARAM_SET for an integer parameter is decoded bytewise when its param_type is
    an integer type and as a plain number when it is REAL32/REAL64.

Refusals: a value the parameter's type cannot hold (an INT32 beyond -2^31..2^31-1, e.g. a REAL32 3e9 or a UINT32
    above 2^31-1; a FLOAT not finite or beyond float32), or outside the catalogue's min / max, or for a read-only
    parameter, changes nothing (the store checks the whole value before storing it) and is answered with the
    PARAM_VALUE of the value in force plus a STATUSTEXT WARNING with the reason. PX4 v1.16
    (mavlink_parameters.cpp) answers nothing at all to a set it does not take (a param_type that is not the
    parameter's: "param types mismatch", an unknown name: "unknown param", both only on its console; it has no
    PARAM_ERROR) and range-checks nothing; the echo tells a client at once that its value was not taken. Log lines
    of sets and refusals are rate-limited per kind; a PARAM_VALUE that cannot be built is skipped (counted in
    ``handler_errors``), so one bad value can never stop a list.

Names: param_id is char[16] and, as MAVLink allows, carries no NUL terminator when the name is 16 characters
long (BAT1_SMBUS_MODEL); bytes after a NUL are padding and are dropped; a name with bytes outside printable
ASCII is unknown (a STATUSTEXT says so, as for any unknown name).

Rate limit: a full list answers a 14-byte request with about 1160 PARAM_VALUEs (some 43 kB), so over UDP the
endpoint could serve as an amplifier towards a spoofed source address. One peer (link and address) gets at most
one full list per ``param_list_interval`` s and none while its list is still going out, and at most
``max_peers`` lists per link are in progress at once; a request beyond that is ignored with a throttled log
line (``stats['param_lists_refused']``). PX4 has no such limit (a repeated request restarts its list); a GCS
that lost part of the list asks for the missing names with PARAM_REQUEST_READ, which is never limited.
"""
from __future__ import annotations

import struct
import time
from typing import Optional, Tuple, Union

from .codec import PARAM_BATCH, Addr, M, decode_param, encode_param, text_bytes
from .transport import Link


def param_name(param_id: Union[str, bytes, bytearray]) -> str:
    """The parameter name a PARAM_SET / PARAM_REQUEST_READ param_id carries: up to the first NUL (16 characters
    when there is none), as str; characters outside printable ASCII are kept, so such a name is simply unknown.

    :param param_id: the decoded field (pymavlink gives str; bytes are accepted too).
    """
    if isinstance(param_id, (bytes, bytearray)):
        param_id = bytes(param_id).decode("ascii", errors="replace")
    return str(param_id).split("\0", 1)[0][:16]


def _printable(name: str) -> str:
    """The name as it may appear in a log line or STATUSTEXT (non-printable characters escaped)."""
    return name if name.isascii() and name.isprintable() else ascii(name)[1:-1]


class ParamProtocol:
    """PARAM_REQUEST_LIST / _READ / PARAM_SET (a part of MavlinkEndpoint)."""

    # parameters ---------------------------------------------------------------------------------------

    def _param_value_msg(self, name: str):
        """PARAM_VALUE of one parameter (call under the lock), index and count as in the sorted list; None (counted
        and logged) if its value cannot be encoded, which the store's type check should make impossible."""
        store = self.owner.sim.fc.params
        try:
            value, ptype = encode_param(store.get(name), store.spec(name).is_int)
            return M.MAVLink_param_value_message(text_bytes(name, 16), value, ptype, store.count(),
                                                 store.index(name))
        except (ValueError, OverflowError, TypeError, struct.error) as exc:
            self._failed(f"PARAM_VALUE of {_printable(name)}", exc)
            return None

    def _on_param_request_list(self, link: Link, addr: Addr, m) -> None:
        """Queue the whole list for this peer unless the rate limit says no; _send_param_batch paces it (PX4
        streams it, too)."""
        key = (link.config.name, addr)
        now = time.monotonic()
        with self._param_lock:
            refusal = self._param_list_refusal(key, now)
            if refusal is None:
                self._param_lists[key] = (link, 0)
                self._param_list_started[key] = now
        if refusal is not None:
            self._count("param_lists_refused")
            self._warn_throttled("param_list", f"uav_sim_bridge: MAVLink PARAM_REQUEST_LIST from {addr[0]}:{addr[1]} "
                                               f"ignored: {refusal} ({self.stats['param_lists_refused']} so far)")

    def _param_list_refusal(self, key: Tuple[str, Addr], now: float) -> Optional[str]:
        """Why a full list to ``key`` is refused now, or None (call under _param_lock)."""
        interval = self.config.param_list_interval
        for old in [k for k, t in self._param_list_started.items() if now - t >= interval]:
            del self._param_list_started[old]  # forget quiet peers: spoofed addresses must not pile up
        if key in self._param_lists:
            return "its list is still being sent"
        started = self._param_list_started.get(key)
        if started is not None:
            return f"it got a full list {now - started:.1f} s ago (at most one per {interval:g} s)"
        if sum(1 for k in self._param_lists if k[0] == key[0]) >= self.config.max_peers:
            return f"{self.config.max_peers} lists are already going out on link {key[0]}"
        return None

    def _send_param_batch(self) -> None:
        """Up to PARAM_BATCH PARAM_VALUEs of each pending list (every receive-loop pass, about 10 ms)."""
        with self._param_lock:
            pending = list(self._param_lists.items())
        for key, (link, start) in pending:
            with self.owner.lock:
                names = self.owner.sim.fc.param_names()
                stop = min(start + PARAM_BATCH, len(names))
                msgs = [self._param_value_msg(names[i]) for i in range(start, stop)]
            for msg in msgs:
                if msg is not None:
                    self._send(link, msg, [key[1]])
            with self._param_lock:
                if self._param_lists.get(key, (None, -1))[1] == start:  # not restarted meanwhile
                    if stop >= len(names):
                        del self._param_lists[key]
                    else:
                        self._param_lists[key] = (link, stop)

    def _on_param_request_read(self, link: Link, addr: Addr, m) -> None:
        wanted = param_name(m.param_id)
        with self.owner.lock:
            names = self.owner.sim.fc.param_names()
            if m.param_index >= 0:
                name = names[m.param_index] if m.param_index < len(names) else None
            else:
                name = wanted if self.owner.sim.fc.has_param(wanted) else None
            msg = self._param_value_msg(name) if name else None
        if msg is None and name:
            return  # known, but its value could not be encoded: counted and logged by _param_value_msg
        if msg is None:
            what = f"index {m.param_index}" if m.param_index >= 0 else f"'{_printable(wanted)}'"
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, f"unknown parameter {what}")
            return
        self._send(link, msg, [addr])

    def _on_param_set(self, link: Link, addr: Addr, m) -> None:
        """PARAM_SET: an accepted value is broadcast by _on_param_changed (as PX4 does); a refused one is echoed
        with the value in force, plus a STATUSTEXT; an unknown name gets only the STATUSTEXT (PX4 sends nothing)."""
        name = param_name(m.param_id)
        with self.owner.lock:
            fc = self.owner.sim.fc
            if not fc.has_param(name):
                ok, reason = False, f"unknown parameter '{_printable(name)}'"
            else:
                try:
                    ok, reason = fc.set_param(name, decode_param(m.param_value, m.param_type))
                except (ValueError, struct.error) as exc:
                    ok, reason = False, f"{name}: {exc}"
            echo = None if ok or not fc.has_param(name) else self._param_value_msg(name)
        if echo is not None:
            self._send(link, echo)
        if ok:
            self._event_log.log("param set", f"uav_sim_bridge: MAVLink param {reason}")
        else:
            self._refusal_log.log("param set refused", f"uav_sim_bridge: MAVLink PARAM_SET refused: {reason}")
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, reason)

    def _on_param_changed(self, name: str, value) -> None:
        """ParamStore listener: every accepted change (MAVLink, mavros, boot) goes out on every link."""
        if self._closed:
            return
        with self.owner.lock:
            msg = self._param_value_msg(name)
        if msg is None:
            return
        for link in self.links:
            self._guarded(f"PARAM_VALUE broadcast on {link.config.name}", self._send, link, msg)
