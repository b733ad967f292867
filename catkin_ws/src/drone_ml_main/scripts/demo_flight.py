#!/usr/bin/env python3
"""Demo flight node: see drone_ml_main.demo_flight."""
from drone_ml_main.demo_flight import main


if __name__ == "__main__":
    main()
