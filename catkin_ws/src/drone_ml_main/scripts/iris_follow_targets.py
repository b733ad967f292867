#!/usr/bin/env python3
"""iris_follow_targets node: see drone_ml_main.nodes.iris_follow_targets."""
from drone_ml_main.nodes.iris_follow_targets import main


if __name__ == "__main__":
    main()
