"""Moved to :mod:`uav_sim_bridge.nodes.lockstep_pilot` (the node modules' home); this old import path re-exports it."""
from uav_sim_bridge.nodes.lockstep_pilot import main, scripted_setpoint  # noqa: F401
