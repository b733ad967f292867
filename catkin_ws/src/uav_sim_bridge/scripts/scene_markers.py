#!/usr/bin/env python3
"""rviz markers of the simulated scene: see uav_sim_bridge.nodes.scene_markers for its params and topics."""
from uav_sim_bridge.nodes.scene_markers import main


if __name__ == "__main__":
    main()
