"""The simulator node's ROS side, split by interface as MAVSDK splits its plugins: the node
(:mod:`uav_sim_bridge.sim_node`) is one class made of one mixin per interface, each in its own module here:

- :mod:`.config`: the node's parameters (:class:`~.config.NodeConfig`, read and checked once)
- :mod:`.setpoints`: the setpoint subscriptions and the lockstep gate they feed
- :mod:`.mavros_services`: mavros's command, mode and mission services
- :mod:`.gazebo_services`: Gazebo's model-state and physics services
- :mod:`.telemetry`: the mavros telemetry topics, /clock, /gazebo/model_states and the static transforms
- :mod:`.cameras`: the camera topics, the render worker and the frames of pipelined lockstep

Why mixins rather than collaborator objects: the interfaces share one lock, one simulator and one gate, and the
loop calls across them at every step (telemetry before a frame, a frame at the gate, a service publishing state);
as methods of the one node they keep their bodies as they were and the loop keeps its order exactly. Each mixin
sets up its own state in one ``_init_<name>`` method that SimNode.__init__ calls, and reads the node's shared
attributes (``sim``, ``lock``, ``primary``, ``prefix``, ``frame_prefix``, names from ``_n`` / ``_private``).
"""
