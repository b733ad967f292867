# drone_ml_main parameters: every value of the thesis parameter tables, thesis names, thesis units.
# Loaded by drone_ml_main.params (yaml fallback) or onto the parameter server with <rosparam file=.../>.
# Angles are in deg as in the thesis; drone_ml_main.params converts them to rad in named helpers.

# --- Table 2.1: cameras, as in the thesis's .sdf files (the simulator's uav_sim_bridge.cameras matches them) -----
frontal_camera_rpy: [0.0, 55.0, 0.0]    # deg, angular position in base_link (pitched 55 deg down)
frontal_camera_xyz: [0.1, 0.0, 0.0]     # m, linear position in base_link
frontal_camera_rate: 10.0               # Hz, update rate
frontal_camera_size: [112, 168]         # pixels, (width, height)
frontal_camera_hfov: 90.0               # deg, horizontal field of view
downward_camera_rpy: [0.0, 90.0, 0.0]   # deg, angular position in base_link (straight down)
downward_camera_xyz: [0.0, 0.0, -0.04]  # m, linear position in base_link
downward_camera_rate: 3.0               # Hz, update rate
downward_camera_size: [10, 10]          # pixels, (width, height)
downward_camera_hfov: 97.0              # deg, horizontal field of view

# --- Table 3.1: U-Net training parameters (read by segmentation/train.py) ---------------------------
unet_buffer_size: 10                    # [-], shuffle buffer (tf); torch shuffles the whole set each epoch instead
unet_epochs: 30                         # [-], passes over the training set
unet_batch_size: 5                      # [-], samples per update
unet_optimizer: adam                    # [-], the only optimizer train.py implements
unet_loss: binary_crossentropy          # [-], the only loss train.py implements
unet_from_logits: false                 # [-], the network outputs probabilities (sigmoid), not logits

# --- Table 2.3: key commands python modules ----------------------------------------------------------
linvel_const: 0.7           # m/s, linear velocity on every axis in "Normal (slow) mode"
angvel_const: 30.0          # deg/s, yaw rate in "Normal (slow) mode"
linvel_const_s: 3.0         # m/s, linear velocity in "Fast mode"
angvel_const_s: 90.0        # deg/s, yaw rate in "Fast mode" (the thesis table misspells it 'sngvel_const_s')
pos_toll: 0.07              # m, "Point follow" box tolerance in all three axes
vel_toll: 0.04              # m/s, "Point follow" speed tolerance (avoids overshooting the point)
publishkey_rate: 20.0       # Hz, publish rate on mavros/setpoint_raw/local

# --- Table 4.1: target allocation algorithm ----------------------------------------------------------
buff_toll: 1.7              # m, tolerance to sort a buffer_matrix slice
targ_LOC_toll: 2.0          # m, tolerance to allocate values to targ_LOC
buffer_matrix_length: 15    # [-], number of slices in buffer_matrix (thesis table: 'buffer matrix lenght')

# --- Table 5.2: control system -----------------------------------------------------------------------
cct: 7.0                    # m, distance switching between close and far flight controls
yaw_lim: 15.0               # deg, yaw tolerance to decide the UAV has turned toward the target
camera_x_targ: 1.6          # m, camera-frame x guidance once the target is seen by the frontal camera
pos_toll_outer: 0.07        # m, camera x-y tolerance to decide the UAV is on top of the target
vel_toll_outer: 0.07        # m/s, x-y speed tolerance for the target to count as reached (thesis table says m)
h_avg_des: 3.5              # m, desired average altitude
p_alt: 3.0                  # 1/s, proportional gain, z control (targ_LOC guidance)
d_alt: 0.7                  # [-], derivative gain, z control (targ_LOC guidance)
p_tx: 2.2                   # [-], proportional gain, x control (visual guidance)
p_ty_far: 35.0              # 1/s or deg/s, proportional gain, y control (visual guidance far)
p_ty_near: 0.5              # 1/s, proportional gain, y control (visual guidance near)
actuatecomm_rate: 10.0      # Hz, rate of the commands sent to the FCU (= frontal_camera_rate: one per frame)

# --- Table 5.4: environment ------------------------------------------------------------------------
cubes_toll: 2.5             # m, minimum x and y distance between moved targets
start_point: [0.0, 0.0, 2.5]  # m, UAV start point of every episode, local frame (x, y, z)
start_yaw: 0.0              # deg, UAV start yaw, local frame
pos_toll_RL: 1.0            # m, x-y tolerance to decide the UAV is on top of a target (reward)
yaw_rate_search: 10.0       # deg/s, yaw rate of the target scan at the start of each episode
time_limit: 100.0           # s, time limit of an episode (thesis table: 'time limit')
max_roll: 90.0              # deg, roll beyond which the UAV counts as upside down
max_pitch: 90.0             # deg, pitch beyond which the UAV counts as upside down
x_max: 22.0                 # m, workspace limit
x_min: -2.0                 # m, workspace limit
y_max: 15.0                 # m, workspace limit
y_min: -10.0                # m, workspace limit
z_max: 10.0                 # m, workspace limit
z_min: -5.0                 # m, workspace limit
x_min_lim: 5.0              # m, margin from x_min within which targets are moved
x_max_lim: 3.0              # m, margin from x_max within which targets are moved
y_max_lim: 3.0              # m, margin from y_max within which targets are moved
y_min_lim: 3.0              # m, margin from y_min within which targets are moved
reward_target_reached: 0.0  # [-], reward when a target is reached
reward_all_target_reached:  # [-], 250 - 3/100 * time^2 with time in s: constant + time_sq_coeff * time^2
  constant: 250.0           # [-]
  time_sq_coeff: -0.03      # 1/s^2
reward_out_of_bounds: 0.0   # [-], reward when the UAV leaves the workspace
reward_upside_down: 0.0     # [-], reward when the UAV flips upside down
reward_action_out_of_bounds: -10.0  # [-], reward for choosing an already reached target (thesis: 'reward_action_out_of_bonds')

# --- Table 5.5: agent --------------------------------------------------------------------------------
n_actions: 5                # [-], length of the action array (thesis table: 'n actions')
nepisodes: 600              # [-], training episodes
nsteps: 30                  # [-], maximum steps per training episode
nep_eval: 100               # [-], evaluation episodes
nst_eval: 10                # [-], maximum steps per evaluation episode
agent: dqn                  # [-], agent specification (dqn_thesis is an SB3 DQN; rl/train.py checks it)
memory: 66                  # [-], replay memory capacity
batch_size: 64              # [-], timesteps per update batch

# --- Workspace additions (not in the thesis tables) --------------------------------------------------
position_noise_sigma: 0.0   # m, sigma of the N(0, sigma) noise added to local x and y (thesis 6.2.1); 0 = off
noise_seed: 0               # [-], seed of the position noise generator
service_timeout: 5.0        # s, wait for a ROS service before giving up
