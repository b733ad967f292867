#!/usr/bin/env python3
from drone_ml_main.snapshots import main
main()
