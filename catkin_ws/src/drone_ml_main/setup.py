"""Installs the drone_ml_main Python library (catkin_python_setup)."""
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=["drone_ml_main"], package_dir={"": "src"}))
