# The control node's state at one frontal frame (actuate_RL_choice ~debug, at the camera rate): what the figures of
# thesis chapter 6 plot (results/plots.py). Positions map ENU (m), yaw ENU (rad), velocities m/s, times sim s.
# A value the frame does not have is NaN (h_avg before the first downward cloud, pid_state while the chased row is
# not in view), so every field stays a number rqt_plot, PlotJuggler and `rostopic echo -p` can plot.
std_msgs/Header header      # stamp: the frame's (sim time); frame_id: the map frame of the positions
float64 t                   # s, the frame's sim time, rounded to 0.1 ms
string phase                # episode phase (control/episode.py Phase): idle, reset, scan, chase, hover, done
int32 target                # the targ_LOC row being chased, -1 none
string mode                 # guidance mode of the frame (control/guidance.py GuidanceMode), "" outside chase
float64[10] targ_LOC        # m, the target memory, 5 rows [x, y] one after the other; [0, 0] = an empty row
float64[10] pixel_coord     # px, 5 rows [u, v]: centroids of the U-Net mask's contours; [-1, -1] = a free row
int32 seen                  # targets seen in this frame
float64[] seen_xy           # m, where: [x, y] of each seen target, one after the other
float64 vx_cmd              # m/s, the guidance's forward velocity command (yaw-rotated FLU)
float64 vy_cmd              # m/s, the guidance's lateral velocity command (yaw-rotated FLU)
float64 yaw_rate_cmd        # rad/s, the guidance's yaw-rate command
float64 vz_cmd              # m/s, up: the downward camera's z PID command
float64 h_avg               # m, the height above the ground from the downward cloud; NaN before the first one
geometry_msgs/Point uav     # m, the position the control node used: FCU estimate plus the thesis 6.2.1 noise
float64 yaw                 # rad, the UAV's yaw
float64[2] noise            # m, the thesis 6.2.1 noise [dx, dy] in uav
float64[3] pid_state        # PID_state of the chased row (thesis 5.1.2): [y_cam, x_cam, distance] m; NaN unseen
