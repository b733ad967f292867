#!/usr/bin/env python3
"""start_RL_learning node (thesis 5.2.3): trains and evaluates with the ROS environment; see drone_ml_main.rl_train."""
from drone_ml_main.rl_train import start_rl_learning_main as main


if __name__ == "__main__":
    main()
