#!/usr/bin/env python3
from drone_ml_main.nodes.mission_markers import main


if __name__ == "__main__":
    main()
