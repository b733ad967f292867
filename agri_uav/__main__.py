"""``python -m agri_uav ...``: the same as the ``agri-uav`` console script."""
import sys

from agri_uav.cli import main

sys.exit(main())
