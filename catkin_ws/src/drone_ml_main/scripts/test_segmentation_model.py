#!/usr/bin/env python3
from drone_ml_main.nodes.test_segmentation_model import main


main()
