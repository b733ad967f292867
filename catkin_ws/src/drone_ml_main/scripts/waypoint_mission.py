#!/usr/bin/env python3
"""waypoint_mission node (GPS-only baseline): see drone_ml_main.nodes.waypoint_mission."""
from drone_ml_main.nodes.waypoint_mission import main


if __name__ == "__main__":
    main()
