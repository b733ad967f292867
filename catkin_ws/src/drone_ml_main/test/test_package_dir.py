"""Where the package finds its data (params.PACKAGE_DIR) and where take_snapshots writes the user's images."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

from drone_ml_main import params
from drone_ml_main.nodes import take_snapshots


SOURCE_PACKAGE = Path(__file__).resolve().parents[1]


def test_source_tree_is_the_package_dir():
    assert params.PACKAGE_DIR == SOURCE_PACKAGE
    assert params.DEFAULT_PARAM_PATH.is_file()


def _installed_params(tmp_path: Path) -> Path:
    """A copy of params.py laid out as an install space puts it: <prefix>/lib/python3/dist-packages/drone_ml_main."""
    module = tmp_path / "prefix" / "lib" / "python3" / "dist-packages" / "drone_ml_main" / "params.py"
    module.parent.mkdir(parents=True)
    shutil.copy(SOURCE_PACKAGE / "src" / "drone_ml_main" / "params.py", module)
    return module


def _package_dir_of(module: Path, ros_package_path: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_PACKAGE_PATH=ros_package_path)
    # the copy run by its path (its __file__ is where an install space puts it), not the source tree's module
    code = "import runpy, sys; print(runpy.run_path(sys.argv[1])['PACKAGE_DIR'])"
    return subprocess.run([sys.executable, "-c", code, str(module)], env=env, capture_output=True, text=True,
                          timeout=60)


def test_installed_layout_finds_the_share_folder_through_rospkg(tmp_path):
    share = tmp_path / "prefix" / "share" / "drone_ml_main"
    share.mkdir(parents=True)
    shutil.copy(SOURCE_PACKAGE / "package.xml", share / "package.xml")
    out = _package_dir_of(_installed_params(tmp_path), str(tmp_path / "prefix" / "share"))
    assert out.returncode == 0, out.stderr
    assert Path(out.stdout.strip()) == share


def test_installed_layout_without_ros_says_what_to_source(tmp_path):
    out = _package_dir_of(_installed_params(tmp_path), str(tmp_path / "nothing_here"))
    assert out.returncode != 0
    assert "not on ROS_PACKAGE_PATH" in out.stderr and "setup.bash" in out.stderr


def test_snapshots_default_under_ros_home(monkeypatch, tmp_path):
    monkeypatch.setenv("ROS_HOME", str(tmp_path / "roshome"))
    assert take_snapshots.images_dir_param(None) == tmp_path / "roshome" / "drone_ml_main" / "snapshots"
    assert take_snapshots.images_dir_param("") == tmp_path / "roshome" / "drone_ml_main" / "snapshots"
    monkeypatch.delenv("ROS_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert take_snapshots.images_dir_param(None) == tmp_path / "home" / ".ros" / "drone_ml_main" / "snapshots"


def test_snapshots_param_expands_home(monkeypatch, tmp_path):
    monkeypatch.setenv("HOME", str(tmp_path))
    assert take_snapshots.images_dir_param("~/shots") == tmp_path / "shots"
    assert take_snapshots.images_dir_param("/data/shots") == Path("/data/shots")
