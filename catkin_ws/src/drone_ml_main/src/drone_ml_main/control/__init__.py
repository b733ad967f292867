"""Vehicle and mission control (thesis 2.4, 2.5, 5.1): the Commander and DroneState of the vehicle, the
guidance and altitude loops, the key controls, and the control node's episode state machine.
"""
