"""The MAVLink parameter protocol of the endpoint on the FCU's PX4 parameter store (paced list, read, set).

Parameter protocol: PARAM_REQUEST_LIST (every PARAM_VALUE with param_count / param_index, index = position
    in the sorted names), PARAM_REQUEST_READ (by id, or by index when param_index >= 0), PARAM_SET (->
    PARAM_VALUE echo with the value now in force, plus a STATUSTEXT when refused). The store is the
    flight controller's, so mavros' param/get|set see the same values. Encoding as PX4
    (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE): integer parameters are MAV_PARAM_TYPE_INT32 with the
    int32 bytes copied into the float field (``struct.pack('<i')`` read back as ``'<f'``), floats are
    MAV_PARAM_TYPE_REAL32. A PARAM_SET for an integer parameter is decoded bytewise when its param_type is
    an integer type and as a plain number when it is REAL32/REAL64.
"""
from __future__ import annotations

import struct

from .codec import PARAM_BATCH, Addr, M, decode_param, encode_param, text_bytes
from .transport import Link


class ParamProtocol:
    """PARAM_REQUEST_LIST / _READ / PARAM_SET (a part of MavlinkEndpoint)."""

    # parameters ---------------------------------------------------------------------------------------

    def _param_value_msg(self, name: str):
        """PARAM_VALUE of one parameter (call under the lock), index and count as in the sorted list."""
        store = self.owner.sim.fc.params
        value, ptype = encode_param(store.get(name), store.spec(name).is_int)
        return M.MAVLink_param_value_message(text_bytes(name, 16), value, ptype, store.count(), store.index(name))

    def _on_param_request_list(self, link: Link, addr: Addr, m) -> None:
        """Queue the whole list for this peer; _send_param_batch paces it (PX4 streams it, too)."""
        with self._param_lock:
            self._param_lists[(link.config.name, addr)] = (link, 0)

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
                self._send(link, msg, [key[1]])
            with self._param_lock:
                if self._param_lists.get(key, (None, -1))[1] == start:  # not restarted meanwhile
                    if stop >= len(names):
                        del self._param_lists[key]
                    else:
                        self._param_lists[key] = (link, stop)

    def _on_param_request_read(self, link: Link, addr: Addr, m) -> None:
        with self.owner.lock:
            names = self.owner.sim.fc.param_names()
            if m.param_index >= 0:
                name = names[m.param_index] if m.param_index < len(names) else None
            else:
                name = m.param_id if m.param_id in names else None
            msg = self._param_value_msg(name) if name else None
        if msg is None:
            what = f"index {m.param_index}" if m.param_index >= 0 else f"'{m.param_id}'"
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, f"unknown parameter {what}")
            return
        self._send(link, msg, [addr])

    def _on_param_set(self, link: Link, addr: Addr, m) -> None:
        """PARAM_SET: an accepted value is broadcast by _on_param_changed (as PX4 does); a refused one is echoed
        with the value in force, plus a STATUSTEXT; an unknown name gets only the STATUSTEXT (PX4 sends nothing)."""
        name = m.param_id
        with self.owner.lock:
            fc = self.owner.sim.fc
            if not fc.has_param(name):
                ok, reason = False, f"unknown parameter '{name}'"
            else:
                try:
                    ok, reason = fc.set_param(name, decode_param(m.param_value, m.param_type))
                except (ValueError, struct.error) as exc:
                    ok, reason = False, f"{name}: {exc}"
            echo = None if ok or not fc.has_param(name) else self._param_value_msg(name)
        if echo is not None:
            self._send(link, echo)
        if ok:
            self._log_info(f"uav_sim_bridge: MAVLink param {reason}")
        else:
            self._log_warn(f"uav_sim_bridge: MAVLink PARAM_SET refused: {reason}")
            self._statustext(link, [addr], M.MAV_SEVERITY_WARNING, reason)

    def _on_param_changed(self, name: str, value) -> None:
        """ParamStore listener: every accepted change (MAVLink, mavros, boot) goes out on every link."""
        if self._closed:
            return
        with self.owner.lock:
            msg = self._param_value_msg(name)
        for link in self.links:
            self._send(link, msg)
