"""The ROS nodes, one module per node, named as its script in scripts/ (which only calls its main()).

Each module is the ROS wiring (parameters, topics, services, timers) around logic that lives in the concept
packages: the node docstrings list their ROS parameters, topics and services with units.
"""
