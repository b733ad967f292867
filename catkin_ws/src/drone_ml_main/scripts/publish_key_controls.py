#!/usr/bin/env python3
from drone_ml_main.key_control_node import main

if __name__ == "__main__":
    main()
