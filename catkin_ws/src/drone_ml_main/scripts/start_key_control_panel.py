#!/usr/bin/env python3
from drone_ml_main.nodes.start_key_control_panel import main


if __name__ == "__main__":
    main()
