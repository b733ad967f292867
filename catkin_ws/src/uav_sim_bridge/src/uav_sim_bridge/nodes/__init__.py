"""ROS nodes of the bridge besides the simulator itself, one module per node, named as its script in scripts/
(which only calls its main()). Each is the ROS wiring around logic that lives in the concept modules; the node
docstrings list their ROS parameters, topics and services with units.
"""
