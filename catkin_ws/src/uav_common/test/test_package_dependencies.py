"""The workspace's Python packages can be dropped into another catkin workspace: `rosdep install` gets everything
their code imports, and `catkin build --install` installs every Python subpackage.

Every Python file of a package (src/, scripts/, tools beside them; test/ for the test dependencies; setup.py for
the build ones) is read with ``ast`` and each top-level module it imports must be declared in the package's
package.xml under its rosdep key (:data:`MODULE_KEYS`). Standard-library modules need nothing, except those Debian
ships apart from python3 (:data:`STDLIB_PACKAGED_APART`). No network, no ROS master.
"""
from __future__ import annotations

import ast
import runpy
import sys
from pathlib import Path
from typing import Dict, Iterator, List, Set, Tuple

import pytest
from catkin_pkg.package import Package, parse_package


SRC = Path(__file__).resolve().parents[2]  # catkin_ws/src
CHECKOUT = SRC.parents[1]  # the repository: agri_uav (the workspace tool) holds generators a test checks

# Import name -> rosdep key: the package's name for ROS packages; for Python packages the key of ros/rosdistro's
# rosdep/python.yaml (*-pip keys install from PyPI). mavsdk has no key there: python3-mavsdk-pip follows the
# *-pip naming (its package.xml says how rosdep skips it).
MODULE_KEYS: Dict[str, str] = {
    # ROS packages (import name = package name)
    **{name: name for name in (
        "rospy", "rosbag", "rosgraph", "roslaunch", "rostest", "message_filters", "tf2_ros", "genpy",
        "std_msgs", "std_srvs", "sensor_msgs", "geometry_msgs", "nav_msgs", "visualization_msgs", "rosgraph_msgs",
        "geographic_msgs", "mavros_msgs", "gazebo_msgs", "diagnostic_msgs", "tf2_msgs",
        "uav_common", "uav_sim_bridge", "drone_ml_main")},
    "catkin_pkg": "python3-catkin-pkg",
    "rospkg": "python3-rospkg",
    "setuptools": "python3-setuptools",
    "numpy": "python3-numpy",
    "psutil": "python3-psutil",
    "cv2": "python3-opencv",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "pytest": "python3-pytest",
    "torch": "python3-torch",
    "onnxruntime": "python3-onnxruntime-pip",
    "pybullet": "python3-pybullet-pip",
    "pymavlink": "python3-pymavlink-pip",
    "gymnasium": "python3-gymnasium-pip",
    "stable_baselines3": "python3-stable-baselines3-pip",
    "sb3_contrib": "python3-sb3-contrib-pip",
    "mavsdk": "python3-mavsdk-pip",
}

# In sys.stdlib_module_names, but a separate Debian/Ubuntu package.
STDLIB_PACKAGED_APART: Dict[str, str] = {"tkinter": "python3-tk"}

# What a file of each kind may rely on: package.xml tags (``depend`` counts as build and exec).
RUN, BUILD, TEST = "exec_depend", "build_depend", "test_depend"


def python_packages() -> List[Path]:
    """The workspace's packages with Python code (a package.xml and a setup.py)."""
    return [p for p in sorted(SRC.iterdir()) if (p / "package.xml").is_file() and (p / "setup.py").is_file()]


def source_files(package_dir: Path) -> Iterator[Tuple[Path, str]]:
    """Every .py file of a package with the kind of dependency its imports are (RUN, BUILD or TEST).

    :param package_dir: the package's folder.
    """
    for path in sorted(package_dir.rglob("*.py")):
        rel = path.relative_to(package_dir)
        if rel == Path("setup.py"):
            yield path, BUILD
        elif rel.parts[0] == "test":
            yield path, TEST
        else:
            yield path, RUN


def imported_modules(path: Path) -> Set[str]:
    """The top-level names of the absolute imports anywhere in a Python file (function-level ones included).

    :param path: the file.
    """
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: Set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.partition(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.partition(".")[0])
    return names


def is_local(module: str, path: Path, kind: str) -> bool:
    """A module the file finds beside itself (a test's helper module), or, for a test, the workspace tool agri_uav
    (a generator of a package's data, checked by the package's test).

    :param module: top-level import name.
    :param path: the importing file.
    :param kind: RUN, BUILD or TEST.
    """
    folders = [path.parent] + ([CHECKOUT] if kind == TEST else [])
    return any((f / f"{module}.py").is_file() or (f / module / "__init__.py").is_file() for f in folders)


def declared(package: Package) -> Dict[str, Set[str]]:
    """The keys each kind of file may import from: exec for RUN, build(tool) for BUILD, any of them for TEST (a
    package is built before it is tested).

    :param package: the parsed package.xml.
    """
    run = {d.name for d in package.exec_depends}
    build = {d.name for d in package.build_depends + package.buildtool_depends}
    return {RUN: run, BUILD: build, TEST: run | build | {d.name for d in package.test_depends}}


def required_key(module: str) -> str:
    """The rosdep key of a non-standard-library module ('' for the standard library, '?' when unknown).

    :param module: top-level import name.
    """
    if module in STDLIB_PACKAGED_APART:
        return STDLIB_PACKAGED_APART[module]
    if module in sys.stdlib_module_names:
        return ""
    return MODULE_KEYS.get(module, "?")


def missing_dependencies(package_dir: Path) -> List[str]:
    """One line per import the package.xml does not declare (or whose key the table does not know).

    :param package_dir: the package's folder.
    """
    package = parse_package(str(package_dir))
    keys = declared(package)
    problems = []
    for path, kind in source_files(package_dir):
        rel = path.relative_to(package_dir.parent)
        for module in sorted(imported_modules(path)):
            key = required_key(module)
            if not key or key == package.name or is_local(module, path, kind):
                continue
            if key == "?":
                problems.append(f"{rel}: imports {module}, which MODULE_KEYS of {Path(__file__).name} does not "
                                f"map to a rosdep key")
            elif key not in keys[kind]:
                tag = "depend> or <exec_depend" if kind == RUN else kind
                problems.append(f"{rel}: imports {module}: {package.name}/package.xml lacks <{tag}>{key}</...>")
    return problems


@pytest.mark.parametrize("package_dir", python_packages(), ids=lambda p: p.name)
def test_package_xml_declares_every_import(package_dir: Path) -> None:
    problems = missing_dependencies(package_dir)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("package_dir", python_packages(), ids=lambda p: p.name)
def test_package_xml_is_format_3(package_dir: Path) -> None:
    package = parse_package(str(package_dir))
    package.validate()
    assert package.package_format == 3


def setup_py_packages(package_dir: Path, monkeypatch: pytest.MonkeyPatch) -> Set[str]:
    """The ``packages`` setup.py hands to setuptools (run with setuptools.setup replaced by a recorder).

    :param package_dir: the package's folder.
    :param monkeypatch: pytest's, restores setuptools.setup and the working folder.
    """
    import setuptools

    recorded: Dict[str, object] = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kwargs: recorded.update(kwargs))
    monkeypatch.chdir(package_dir)  # generate_distutils_setup reads ./package.xml
    runpy.run_path(str(package_dir / "setup.py"), run_name="__main__")
    return set(recorded.get("packages", ()))


@pytest.mark.parametrize("package_dir", python_packages(), ids=lambda p: p.name)
def test_setup_py_installs_every_subpackage(package_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # The devel space finds a subpackage setup.py leaves out (its relay extends __path__ to src/); an install
    # space does not, and the import fails only there.
    src = package_dir / "src"
    on_disk = {".".join(p.parent.relative_to(src).parts) for p in src.rglob("__init__.py")}
    listed = setup_py_packages(package_dir, monkeypatch)
    assert on_disk - listed == set(), f"{package_dir.name}/setup.py does not install {sorted(on_disk - listed)}"


def test_the_table_flags_an_undeclared_import(tmp_path: Path) -> None:
    # The check itself: a package importing cv2 without declaring python3-opencv is reported, naming all three.
    (tmp_path / "package.xml").write_text(
        '<?xml version="1.0"?><package format="3"><name>demo</name><version>0.0.0</version>'
        '<description>d</description><maintainer email="dev@example.com">m</maintainer><license>BSD</license>'
        '<buildtool_depend>catkin</buildtool_depend><exec_depend>python3-numpy</exec_depend></package>')
    (tmp_path / "scripts").mkdir()
    (tmp_path / "scripts" / "node.py").write_text("import os\nimport numpy\nfrom cv2 import imread\n")
    problems = missing_dependencies(tmp_path)
    assert len(problems) == 1 and "node.py" in problems[0] and "cv2" in problems[0]
    assert "python3-opencv" in problems[0]
