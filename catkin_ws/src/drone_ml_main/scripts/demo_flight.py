#!/usr/bin/env python3
"""Demo flight node: see drone_ml_main.nodes.demo_flight."""
from drone_ml_main.nodes.demo_flight import main


if __name__ == "__main__":
    main()
