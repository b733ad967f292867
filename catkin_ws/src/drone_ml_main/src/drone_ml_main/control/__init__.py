"""Vehicle and mission control (thesis 2.4, 2.5, 5.1): the Commander and DroneState of the vehicle, the
guidance and altitude loops, the key controls, and the control node's logic: its episode state machine, its action
gate, frame responder, ROS episode world and camera mount (the node itself, nodes/actuate_RL_choice.py, is wiring).
"""
