#!/usr/bin/env python3
"""Scripted lockstep pilot: see uav_sim_bridge.nodes.lockstep_pilot."""
from uav_sim_bridge.nodes.lockstep_pilot import main


if __name__ == "__main__":
    main()
