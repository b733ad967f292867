"""Installs the drone_ml_main Python library (catkin_python_setup)."""
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup


SUBPACKAGES = ("control", "memory", "nodes", "perception", "results", "results.rviz", "rl", "segmentation")
PACKAGES = ["drone_ml_main"] + [f"drone_ml_main.{sub}" for sub in SUBPACKAGES]

setup(**generate_distutils_setup(packages=PACKAGES, package_dir={"": "src"}))
