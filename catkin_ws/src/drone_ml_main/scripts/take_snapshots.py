#!/usr/bin/env python3
from drone_ml_main.nodes.take_snapshots import main


if __name__ == "__main__":
    main()
