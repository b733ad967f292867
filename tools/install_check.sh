#!/usr/bin/env bash
# The workspace's packages work from an install space, as in someone else's workspace: builds a copy of
# catkin_ws/src into a throwaway workspace with `catkin config --install`, then, in a clean environment that sources
# only that install/setup.bash (and puts the project venv's bin/ first on PATH, as activating it would: an installed
# node starts with `#!/usr/bin/env python3`), imports every node module, runs one rostest against the installed
# launch files, nodes, modules and data, and flies one mission (mission.launch, vineyard_row seed 10000) from it.
# Nothing of the source tree or its devel space is on any path.
#
# Usage: tools/install_check.sh [PKG TEST]   (default: uav_sim_bridge bridge_cameras)
#   KEEP=1 keeps the temporary folder (it is always kept, and named, when the check fails).
# The test node is not installed (an install space holds nodes, not tests): it runs from a throwaway package,
# install_check, put on ROS_PACKAGE_PATH beside the install space.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
pkg="${1:-uav_sim_bridge}"
test_name="${2:-bridge_cameras}"
tmp="$(mktemp -d /tmp/install_check.XXXXXX)"
ws="$tmp/ws"
start=$SECONDS

log() { printf '[install-check] %s\n' "$*"; }
fail() {
  log "FAIL: $* (logs and workspace kept in $tmp; $((SECONDS - start)) s)"
  exit 1
}
# A shell that knows nothing of this checkout's environment: only HOME, PATH and what the command sources.
clean_shell() {
  env -i HOME="$tmp/home" LANG=C.UTF-8 TERM=dumb PATH="$1" ROS_HOME="$tmp/ros_home" \
    bash --noprofile --norc -c "$2"
}
[ -x "$venv/bin/python3" ] || fail "no project venv at $venv: run make setup"
[ -f "$root/catkin_ws/src/$pkg/test/$test_name.test" ] || fail "no test $pkg/test/$test_name.test"
mkdir -p "$tmp/home" "$tmp/ros_home" "$ws"

# 1. The sources, without the generated segmentation data set (not installed) or byte code; CATKIN_IGNORE markers
#    (agri_uav/interface_packages.py's choice of interface packages) come along.
tar -C "$root/catkin_ws" --exclude=src/drone_ml_main/segmentation_model/dataset --exclude=__pycache__ -cf - src \
  | tar -C "$ws" -xf -

# 2. The install space. PYTHON_EXECUTABLE as tools/setup.sh sets it; testing on, so the check also sees that the
#    test nodes stay out of the install space. Only genpy's messages: the packages are Python, and the C++ and
#    Lisp ones of the interface packages would take most of the build.
log "building an install space in $ws/install"
clean_shell /usr/local/bin:/usr/bin:/bin "export ROS_LANG_DISABLE=gencpp:genlisp && cd '$ws' && catkin init >/dev/null \
  && catkin config --install \
  --cmake-args -DPYTHON_EXECUTABLE='$venv/bin/python3' -DCATKIN_ENABLE_TESTING=ON -DCMAKE_BUILD_TYPE=Release \
  >/dev/null && catkin build --no-status --no-notify --summarize" >"$tmp/build.log" 2>&1 \
  || { tail -n 30 "$tmp/build.log"; fail "catkin build of the install space"; }
install="$ws/install"
stray="$(find "$install/lib" -name '*_node_test.py' | head -n 3)"
[ -z "$stray" ] || fail "test nodes installed as programs: $stray"
for f in share/uav_sim_bridge/config/px4_parameters.json share/drone_ml_main/config/Iris_param.yaml \
         share/drone_ml_main/segmentation_model/model/unet_weights.pt \
         share/drone_ml_main/segmentation_model/model/unet64_weights.pt share/uav_sim_bridge/launch \
         share/uav_sim_bridge/urdf/iris.urdf share/uav_sim_bridge/config/scene.rviz; do
  [ -e "$install/$f" ] || fail "not installed: $f"
done

# 3. The test package: the package's .test, its <test> node taken from install_check, the node beside it.
check_pkg="$tmp/test_packages/install_check"
mkdir -p "$check_pkg"
cat >"$check_pkg/package.xml" <<'EOF'
<?xml version="1.0"?>
<package format="3">
  <name>install_check</name><version>0.0.0</version><description>tools/install_check.sh's test node</description>
  <maintainer email="dev@agri-uav.invalid">agri-uav workspace</maintainer><license>BSD-3-Clause</license>
  <buildtool_depend>catkin</buildtool_depend>
</package>
EOF
sed -E '/<test /s/pkg="[^"]+"/pkg="install_check"/' "$root/catkin_ws/src/$pkg/test/$test_name.test" \
  >"$check_pkg/$test_name.test"
grep -q 'pkg="install_check"' "$check_pkg/$test_name.test" || fail "no <test pkg=...> line in $test_name.test"
for node in "$root/catkin_ws/src/$pkg/test/"*_node_test.py; do install -m 755 "$node" "$check_pkg/"; done

# 4. From the install space only: where Python finds the packages, every node module imports, then the rostest.
run_path="$venv/bin:/usr/local/bin:/usr/bin:/bin"
env_setup="source '$install/setup.bash' && export ROS_PACKAGE_PATH='$tmp/test_packages':\$ROS_PACKAGE_PATH"
cat >"$tmp/imports.py" <<'EOF'
import importlib, pkgutil, sys
prefix = sys.argv[1]
import drone_ml_main.params, uav_common, uav_sim_bridge
for module in (drone_ml_main.params, uav_common, uav_sim_bridge):
    assert module.__file__.startswith(prefix), f"{module.__name__} comes from {module.__file__}, not {prefix}"
assert str(drone_ml_main.params.PACKAGE_DIR).startswith(prefix), drone_ml_main.params.PACKAGE_DIR
names = ["uav_sim_bridge.sim_node", "uav_sim_bridge.nodes.lockstep_pilot"]
names += [m.name for m in pkgutil.iter_modules(importlib.import_module("drone_ml_main.nodes").__path__,
                                               "drone_ml_main.nodes.")]
for name in names:
    importlib.import_module(name)
print(f"{len(names)} node modules import from {prefix}; package data in {drone_ml_main.params.PACKAGE_DIR}")
EOF
log "importing the installed packages and their node modules"
clean_shell "$run_path" "$env_setup && cd '$tmp' && python3 imports.py '$install'" >"$tmp/imports.log" 2>&1 \
  || { tail -n 30 "$tmp/imports.log"; fail "an installed module does not import"; }
tail -n 1 "$tmp/imports.log"
log "rostest install_check $test_name.test (the $pkg test, against the install space)"
if clean_shell "$run_path" "$env_setup && rostest --text install_check '$test_name.test'" >"$tmp/rostest.log" 2>&1 \
   && grep -q "SUMMARY" "$tmp/rostest.log" && grep -q "RESULT: SUCCESS" "$tmp/rostest.log"; then
  grep -E "\* (RESULT|TESTS|ERRORS|FAILURES)" "$tmp/rostest.log" | sed "s/\x1b\[[0-9;]*m//g" || true
else
  tail -n 40 "$tmp/rostest.log"
  fail "rostest $test_name from the install space"
fi

# 5. A short mission from the install space: mission.launch (simulator, control node with the installed U-Net,
#    policy node, recorder) on its own master port, ending by itself once the policy node wrote the summary.
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
mission="$tmp/mission"
mkdir -p "$mission"  # roslaunch creates no folder: the recorder needs OUT to exist (make mission creates it)
log "a mission from the install space: mission.launch vineyard_row seed 10000 (master port $port)"
clean_shell "$run_path" "$env_setup && export ROS_MASTER_URI=http://127.0.0.1:$port ROS_HOSTNAME=127.0.0.1 \
  && timeout -s INT -k 30 600 roslaunch -p $port drone_ml_main mission.launch scenario:=vineyard_row seed:=10000 \
  out:='$mission' mavlink:=false" >"$tmp/mission.log" 2>&1 || true
[ -f "$mission/summary.json" ] || { tail -n 30 "$tmp/mission.log"; fail "the mission wrote no summary"; }
"$venv/bin/python3" -m agri_uav.install_check_summary "$mission/summary.json" \
  || { tail -n 30 "$tmp/mission.log"; fail "the installed mission did not succeed"; }
[ -f "$mission/mission.bag" ] || fail "the mission's bag is missing"
log "PASS: $pkg $test_name and a mission from an install space ($((SECONDS - start)) s)"
[ "${KEEP:-0}" = 1 ] && log "kept $tmp" || rm -rf "$tmp"
