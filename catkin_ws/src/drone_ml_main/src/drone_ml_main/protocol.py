"""The words the thesis's nodes exchange: actions (table 5.1), results and done reasons (table 5.3), topic names.

The control node (nodes/actuate_RL_choice.py) reads an action on ``RL_choice`` and answers on
``RL_episode_status`` with a status (drone_ml_main/EpisodeStatus) whose result is one of :data:`RESULTS` and whose
done_reason is one of :data:`DONE_REASONS` or ""; the state_cam observation goes out on ``BGRcam_state_env_topic``.
The typed messages and the records they carry are in :mod:`drone_ml_main.protocol_messages`. The policies
(nodes/iris_follow_targets.py), the ROS RL environment, the plots and the summary read the same names from here.
"""
from __future__ import annotations

from typing import FrozenSet, Tuple


N_TARGETS: int = 5
"""Targets per episode: targ_LOC rows and target actions 0..4 (table 5.5 'n actions')."""

# --- actions on RL_choice (std_msgs/Int32, table 5.1) -------------------------------------------------------------
TARGET_ACTIONS: Tuple[int, ...] = tuple(range(N_TARGETS))  # fly to targ_LOC row n
ACTION_RESET: int = 100  # stop, fly to start_point, clear targ_LOC, move the cubes to a new layout
ACTION_SCAN: int = 101   # yaw right, left and back at yaw_rate_search
ACTIONS: FrozenSet[int] = frozenset(TARGET_ACTIONS + (ACTION_RESET, ACTION_SCAN))

# --- "result" of a status on RL_episode_status ---------------------------------------------------------------------
RESULT_REACHED = "reached"                  # the chosen target was reached
RESULT_ALREADY_REACHED = "already_reached"  # the chosen target had been reached before
RESULT_UNKNOWN_TARGET = "unknown_target"    # the chosen row is empty, or was forgotten as a phantom
RESULT_EPISODE_DONE = "episode_done"        # the episode ended while no target was chosen (done_reason says why)
RESULT_RESET_DONE = "reset_done"            # at start_point, cubes moved ("true_targets" lists them)
RESULT_SCAN_DONE = "scan_done"              # the scan is over; the episode clock runs from the first one
RESULTS: Tuple[str, ...] = (RESULT_REACHED, RESULT_ALREADY_REACHED, RESULT_EPISODE_DONE, RESULT_RESET_DONE,
                            RESULT_SCAN_DONE, RESULT_UNKNOWN_TARGET)
STEP_RESULTS: FrozenSet[str] = frozenset({RESULT_REACHED, RESULT_ALREADY_REACHED, RESULT_EPISODE_DONE,
                                          RESULT_UNKNOWN_TARGET})
"""Results that answer a target action (0..4)."""

# --- "done_reason" (table 5.3, thesis spelling), in the order the checks are evaluated -----------------------------
IS_OUT_OF_BONDS = "is_out_of_bonds"
IS_UPSIDE_DOWN = "is_upside_down"
IS_DISARMED = "is_disarmed"
TIME_IS_UP = "time_is_up"
ALL_TARGET_REACHED = "all_target_reached"
DONE_REASONS: Tuple[str, ...] = (IS_OUT_OF_BONDS, IS_UPSIDE_DOWN, IS_DISARMED, TIME_IS_UP, ALL_TARGET_REACHED)

# --- topics and parameters ---------------------------------------------------------------------------------------
# Every topic name is relative: it resolves in the node's namespace (/RL_choice in the root namespace, /uav1/RL_choice
# in <group ns="uav1">), so a namespace isolates a mission (drone_ml_main.names).
ACTION_TOPIC = "RL_choice"                  # std_msgs/Int32
STATUS_TOPIC = "RL_episode_status"          # drone_ml_main/EpisodeStatus, latched
STATE_TOPIC = "BGRcam_state_env_topic"      # std_msgs/Float32MultiArray, state_cam flattened (12 floats)
DEBUG_TOPIC = "actuate_RL_choice/debug"     # drone_ml_main/ControlDebug per frontal frame (the control node's ~debug)
PREDICTION_TOPIC = "prediction_img"         # sensor_msgs/Image mono8, the U-Net mask
CONTOUR_TOPIC = "contour_img"               # sensor_msgs/Image bgr8, thesis 4.1.3
KEY_TOPIC = "key_control"                   # std_msgs/String: a key name or "g x y z" (the key-control panel's)
SCENARIO_SEED_PARAM = "RL_scenario_seed"    # int: the target layout of the next reset (set by an RL environment)
# The mission's parameter namespace, relative like the topics: the launch files load the catalogue
# (config/Iris_param.yaml) and the mission-wide values (thesis_mode, switches, position_noise_sigma, noise_seed) under
# it, so in <group ns="uav1"> they are /uav1/mission/...; drone_ml_main.params reads ~name, then mission/name
MISSION_NS = "mission"
FRONTAL_IMAGE_TOPIC = "depth_camera_frontal/rgb/image_raw"
# what the control node reads: the depth images (32FC1, m) and the frontal pinhole; it rebuilds the cloud from them
# bit for bit (uav_common.pinhole), a third of the bytes of the PointCloud2
FRONTAL_DEPTH_TOPIC = "depth_camera_frontal/depth/image_raw"
FRONTAL_DEPTH_INFO_TOPIC = "depth_camera_frontal/depth/camera_info"
DOWNWARD_DEPTH_TOPIC = "depth_camera_downward/depth/image_raw"
SIMULATOR_NODE = "uav_sim_bridge"           # the simulator beside the nodes (its parameters: lockstep_timeouts)
GROUND_TRUTH_TOPIC = SIMULATOR_NODE + "/ground_truth/odom"  # nav_msgs/Odometry, the simulator's true pose

# --- defaults of the name parameters every node reads (drone_ml_main.names) -----------------------------------
MAVROS_NS = "mavros"        # ~mavros_ns: mavros's namespace inside the node's
MODEL_NAME = "iris"         # ~model_name: the vehicle's model in Gazebo's (global) services
MAP_FRAME = "map"           # ~map_frame: the local ENU frame of every position the nodes exchange (REP-105)
BASE_FRAME = "base_link"    # ~base_frame: the vehicle's body frame (FLU, REP-103)
