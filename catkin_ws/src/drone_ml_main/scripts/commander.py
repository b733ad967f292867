#!/usr/bin/env python3
from drone_ml_main.commander import main
main()
