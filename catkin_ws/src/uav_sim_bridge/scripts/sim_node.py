#!/usr/bin/env python3
"""uav_sim_bridge simulator node: see uav_sim_bridge.sim_node for its params, topics and services."""
from uav_sim_bridge.sim_node import main


if __name__ == "__main__":
    main()
