# ODE solver settings.
# Wire-compatible with upstream gazebo_msgs (gazebo_ros_pkgs noetic-devel); field names, types, order and constants as there.

bool auto_disable_bodies
uint32 sor_pgs_precon_iters
uint32 sor_pgs_iters
float64 sor_pgs_w
float64 sor_pgs_rms_error_tol
float64 contact_surface_layer
float64 contact_max_correcting_vel
float64 cfm
float64 erp
uint32 max_contacts
