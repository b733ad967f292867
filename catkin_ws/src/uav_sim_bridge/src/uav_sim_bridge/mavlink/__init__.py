"""The simulated PX4's MAVLink side: an endpoint that speaks MAVLink v2 over UDP the way PX4 SITL does.

- :mod:`.codec`: message ids, frames, PARAM_VALUE byte-wise encoding and the setpoint translation (pure);
- :mod:`.transport`: the UDP links (PX4 SITL instance 0's ports) and their streams;
- :mod:`.messages`: the telemetry each stream sends and PX4's default rates;
- :mod:`.command_handlers`, :mod:`.param_protocol`, :mod:`.mission_protocol`: the microservices;
- :mod:`.endpoint`: :class:`MavlinkEndpoint`, the thread that owns the sockets and ties them together.
"""
from .codec import decode_param, encode_param, setpoint_from_local_ned
from .endpoint import MavlinkEndpoint
from .transport import LinkConfig, MavlinkConfig

__all__ = ["LinkConfig", "MavlinkConfig", "MavlinkEndpoint", "decode_param", "encode_param",
           "setpoint_from_local_ned"]
