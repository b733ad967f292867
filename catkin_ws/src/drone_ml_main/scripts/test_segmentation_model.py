#!/usr/bin/env python3
from drone_ml_main.segmentation_node import main
main()
