# Sourced by the workspace's setup.sh (setup.bash, setup.zsh): keep ROS on this machine unless the shell opts in to
# the network (docs/network.md).
# 1. A loopback ROS_IP when the shell names no address: the master a plain roslaunch starts, and every rospy node,
#    then bind 127.0.0.1 (rosgraph.network.get_bind_address); setting ROS_IP or ROS_HOSTNAME first overrides it.
if [ -z "${ROS_IP+set}" ] && [ -z "${ROS_HOSTNAME+set}" ]; then
  export ROS_IP=127.0.0.1
fi
# 2. The bind() shim for roscpp programs (libxmlrpcpp ignores ROS_IP): appended to LD_PRELOAD once, and only when
#    it has been built, so a clean workspace's shell gets no loader warning.
_uav_loopback_bind_so="$CATKIN_ENV_HOOK_WORKSPACE/lib/libuav_loopback_bind.so"
if [ -f "$_uav_loopback_bind_so" ]; then
  case " ${LD_PRELOAD:-} " in
    *" $_uav_loopback_bind_so "*) ;;
    *) export LD_PRELOAD="${LD_PRELOAD:+$LD_PRELOAD }$_uav_loopback_bind_so" ;;
  esac
fi
unset _uav_loopback_bind_so
