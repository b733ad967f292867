"""Installs the uav_common Python library (catkin_python_setup)."""
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup


setup(**generate_distutils_setup(packages=["uav_common"], package_dir={"": "src"}))
