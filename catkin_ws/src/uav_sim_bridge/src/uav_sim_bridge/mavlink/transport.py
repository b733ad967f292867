"""The UDP links of the MAVLink endpoint: their configuration (PX4 SITL instance 0's ports by default) and state.
"""
from __future__ import annotations

import math
import socket
import threading
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Dict, Optional, Protocol, Sequence, Tuple

from ..fcu.links import GCS_HEARTBEAT_TIMEOUT
from ..fcu.mission import MAX_MISSION_ITEMS
from .codec import COMPONENT_ID, SYSTEM_ID, Addr, M


if TYPE_CHECKING:  # typing only: the simulator imports this package
    from ..sim_core import Simulator


# PX4 SITL instance 0 defaults (px4-rc.mavlink): GCS link and offboard (API) link.
PX4_GCS_LOCAL_PORT = 18570
PX4_GCS_REMOTE_PORT = 14550
PX4_OFFBOARD_LOCAL_PORT = 14580
PX4_OFFBOARD_REMOTE_PORT = 14540

# The most items a MISSION_COUNT may announce: PX4 SITL's mission storage (its one home, with the source lines,
# is uav_sim_bridge.fcu.mission.MAX_MISSION_ITEMS); a larger count is answered MAV_MISSION_NO_SPACE.
PX4_MAX_MISSION_ITEMS = MAX_MISSION_ITEMS


# --- configuration ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class LinkConfig:
    """One UDP link: the local port it binds (0 = any free port), the port it streams to on ``remote_host``
    (0 = only to learned peers) and the stream profile ('normal' = PX4's GCS defaults, 'onboard' = API)."""

    name: str
    local_port: int
    remote_port: int
    profile: str = "normal"


@dataclass(frozen=True)
class MavlinkConfig:
    """Endpoint configuration; the defaults are PX4 SITL instance 0 on loopback."""

    bind: str = "127.0.0.1"
    remote_host: str = "127.0.0.1"
    links: Tuple[LinkConfig, ...] = (
        LinkConfig("gcs", PX4_GCS_LOCAL_PORT, PX4_GCS_REMOTE_PORT, "normal"),
        LinkConfig("offboard", PX4_OFFBOARD_LOCAL_PORT, PX4_OFFBOARD_REMOTE_PORT, "onboard"),
    )
    system_id: int = SYSTEM_ID
    component_id: int = COMPONENT_ID
    heartbeat_period: float = 1.0  # s, wall clock
    mission_retry: float = 0.25  # s (wall) before the expected mission item is requested again (PX4: 250 ms)
    mission_timeout: float = 5.0  # s without a new item, of sim time and of wall time both, before an upload is
    # abandoned (PX4: 5 s of its lockstepped clock after the partner's last message)
    # s (wall) per announced item: an upload slower on average is abandoned too, so a client trickling items
    # cannot hold the one upload slot for long (10,000 items: 505 s at most; a client on loopback takes ms each)
    mission_item_budget: float = 0.05
    mission_max_items: int = PX4_MAX_MISSION_ITEMS  # a larger MISSION_COUNT is answered MAV_MISSION_NO_SPACE
    param_list_interval: float = 5.0  # s (wall): at most one full PARAM_REQUEST_LIST answer per peer in this time
    peer_timeout: float = 30.0  # s (wall) of silence before a learned peer is no longer streamed to
    max_peers: int = 8  # per link

    @staticmethod
    def px4_sitl(bind: str = "127.0.0.1", gcs_port: int = PX4_GCS_LOCAL_PORT,
                 gcs_remote_port: int = PX4_GCS_REMOTE_PORT, offboard_port: int = PX4_OFFBOARD_LOCAL_PORT,
                 offboard_remote_port: int = PX4_OFFBOARD_REMOTE_PORT, remote_host: str = "127.0.0.1",
                 **kwargs) -> "MavlinkConfig":
        """The two PX4 SITL links; a local port < 0 leaves that link out."""
        links = []
        if gcs_port >= 0:
            links.append(LinkConfig("gcs", int(gcs_port), int(gcs_remote_port), "normal"))
        if offboard_port >= 0:
            links.append(LinkConfig("offboard", int(offboard_port), int(offboard_remote_port), "onboard"))
        return MavlinkConfig(bind=bind, remote_host=remote_host, links=tuple(links), **kwargs)


@dataclass
class Stream:
    default_interval: float
    interval: float
    next_sim: float = 0.0
    next_wall: float = 0.0


@dataclass
class Link:
    config: LinkConfig
    sock: socket.socket
    mav: "M.MAVLink"
    streams: Dict[int, Stream]
    default_remote: Optional[Addr]
    peers: Dict[Addr, float] = field(default_factory=dict)  # address -> wall time last heard
    lock: threading.Lock = field(default_factory=threading.Lock)
    gcs_heard: float = -math.inf  # wall time of the last HEARTBEAT of a ground station (MAV_TYPE_GCS) here

    def gcs_connected(self, wall: float) -> bool:
        """PX4's is_gcs_connected(): a GCS HEARTBEAT within 2.5 s on this link (STATUSTEXT goes only there)."""
        return wall - self.gcs_heard < GCS_HEARTBEAT_TIMEOUT

    @property
    def local_address(self) -> Addr:
        return self.sock.getsockname()[:2]


class EndpointOwner(Protocol):
    """What the endpoint needs of the process it lives in (SimNode, or a test harness around a Simulator)."""

    sim: "Simulator"  # the vehicle, FCU (``sim.fc``: modes, params, mission) and clock (``sim.time``, s)
    lock: Any  # guards every access to ``sim``

    def execute_command_long(self, command: int, params: Sequence[float]) -> Tuple[int, str]:
        """A MAV_CMD on the FCU: (MAV_RESULT, reason)."""
