# One answer of the control node on RL_episode_status (latched): the action it answers, the result, and the
# episode's state after it (thesis 5.2.3, tables 5.1 and 5.3). The action numbers, result words and done reasons
# are drone_ml_main/protocol.py's. Positions map ENU (m), times sim s. A value a status does not carry is NaN
# (positions), -1 (target), empty (true_targets, switches) or "" (done_reason).
std_msgs/Header header               # stamp: the frame whose handling produced it (sim time); frame_id: map frame
uint32 seq                           # one more per status of this node
int32 action                         # the table 5.1 action answered; -1: the node ended the episode on its own
string result                        # protocol.RESULTS
float64 t                            # s, sim time of the status, rounded to 0.1 ms
float64 t_episode                    # s, the episode clock: since the end of the first scan (0 before it)
int32 targets_reached                # targets reached in this episode so far
int32 episode                        # the episode's number: 1 after the first reset
int32 target                         # the targ_LOC row answered (already_reached, unknown_target, reached); -1
bool lost                            # unknown_target: the chased row was forgotten, not found where stored
string done_reason                   # protocol.DONE_REASONS (table 5.3), "" while the episode goes on
float64[2] uav_xy                    # m, reached: where the guidance believed the UAV (FCU estimate + noise)
float64[2] uav_true_xy               # m, reached: where the UAV truly was (Gazebo get_model_state)
float64[2] target_xy                 # m, reached: the targ_LOC row reached
float64[] true_targets               # m, reset_done: where the cubes were put, [x, y] of each in turn
float64[12] state_cam                # thesis 5.2.1: 5 targ_LOC rows ([100, 100] = reached), then the UAV x, y
uint32 fallback_pose_wait            # frames so far that read an older pose: ~pose_wait ran out
uint32 fallback_action_wait          # statuses so far the policy did not answer within ~action_wait
uint32 fallback_callback_error       # frames so far whose handling failed (answered with a hold setpoint)
uint32 fallback_param_server         # parameter reads so far answered from Iris_param.yaml: no parameter server
bool thesis_mode                     # reset_done: the thesis's algorithms exactly (drone_ml_main.thesis_mode)
diagnostic_msgs/KeyValue[] switches  # reset_done: every switch the episode runs with (drone_ml_main.thesis_mode)
