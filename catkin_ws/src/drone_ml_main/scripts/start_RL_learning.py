#!/usr/bin/env python3
from drone_ml_main.nodes.start_RL_learning import main


if __name__ == "__main__":
    main()
