"""Shared by the thesis package and the simulator; imports neither (nor pybullet, cv2 or torch).

- :mod:`uav_common.frames`: REP-103/105 frames and every ENU/NED, FLU/FRD, quaternion and geodetic conversion;
- :mod:`uav_common.sensor_messages`: numpy <-> sensor_msgs Image / PointCloud2;
- :mod:`uav_common.pinhole`: the depth cameras' rays and the organised cloud of a depth image;
- :mod:`uav_common.scenarios`: the thesis's target layouts (table 5.4, section 6.1.2);
- :mod:`uav_common.appearances`: the names of the simulator's appearance presets.
"""
