#!/usr/bin/env python3
"""actuate_RL_choice node: see drone_ml_main.actuate_rl_choice."""
from drone_ml_main.actuate_rl_choice import main


if __name__ == "__main__":
    main()
