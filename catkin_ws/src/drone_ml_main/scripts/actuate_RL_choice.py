#!/usr/bin/env python3
"""actuate_RL_choice node: see drone_ml_main.nodes.actuate_RL_choice."""
from drone_ml_main.nodes.actuate_RL_choice import main


if __name__ == "__main__":
    main()
