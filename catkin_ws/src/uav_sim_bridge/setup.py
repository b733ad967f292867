"""Installs the uav_sim_bridge Python library (catkin_python_setup)."""
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=["uav_sim_bridge", "uav_sim_bridge.fcu", "uav_sim_bridge.mavlink",
                                            "uav_sim_bridge.nodes", "uav_sim_bridge.ros",
                                            "uav_sim_bridge.world"],
                                  package_dir={"": "src"}))
