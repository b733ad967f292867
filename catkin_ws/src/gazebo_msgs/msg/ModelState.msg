# Set a model's pose and twist (the frame is reference_frame; empty or "world" means the world frame).
string model_name
geometry_msgs/Pose pose
geometry_msgs/Twist twist
string reference_frame
