"""docker/: the image's layers (dependencies before the source), its build context (.dockerignore), VNC with a
password on the host's loopback, and `make docker-test`, run here against a stand-in `docker` client: it skips with
a message where no engine answers, and builds then runs `make test` where one does. No Docker engine is needed."""
from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path
from typing import List, Tuple

import pytest


ROOT = Path(__file__).resolve().parents[1]
SKIP_MESSAGE = "docker-test: no Docker engine reachable (docker info failed): skipped"


def _instructions() -> List[Tuple[str, str]]:
    """(INSTRUCTION, arguments) of docker/Dockerfile, continuation lines joined, comments left out."""
    text = re.sub(r"\\\n", " ", (ROOT / "docker" / "Dockerfile").read_text())
    found = []
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            word, _, rest = line.partition(" ")
            found.append((word.upper(), " ".join(rest.split())))
    return found


def _index(instructions: List[Tuple[str, str]], word: str, pattern: str) -> int:
    hits = [i for i, (w, rest) in enumerate(instructions) if w == word and re.search(pattern, rest)]
    assert len(hits) == 1, (word, pattern, instructions)
    return hits[0]


def _deps_phase_files() -> List[str]:
    """The workspace files `tools/setup.sh --deps` reads: those it names before its --deps exit."""
    script = (ROOT / "tools" / "setup.sh").read_text()
    deps_part = script[:script.index('if [ "$deps_only" -eq 1 ]')]
    names = set(re.findall(r"(?<![\w/.$-])((?:tools/)?[\w-]+\.txt)", deps_part))
    assert names, "setup.sh names no dependency list before its --deps exit"
    return sorted(names)


def test_dependency_layers_come_before_the_source() -> None:
    steps = _instructions()
    deps = _index(steps, "RUN", r"tools/setup\.sh --deps")
    source = _index(steps, "COPY", r"^\. /workspace/?$")
    build = _index(steps, "RUN", r"^make setup$")
    assert deps < source < build, steps
    copied = []
    for word, rest in steps[:deps]:
        if word == "COPY":
            *sources, _dest = rest.split()
            copied += sources
    for path in copied:  # single files only: a source edit must not touch the layers of the dependencies
        assert (ROOT / path).is_file(), f"{path}: only the files the dependency install reads go before the source"
    assert "tools/setup.sh" in copied
    for needed in _deps_phase_files():
        assert needed in copied, f"tools/setup.sh --deps reads {needed}, copied only with the whole tree"
    apt_after = [rest for word, rest in steps[source:] if word == "RUN" and "apt-get" in rest]
    assert not apt_after, f"Debian packages installed after the source is copied: {apt_after}"


def test_torch_is_installed_pinned_and_first_by_the_deps_phase() -> None:
    script = (ROOT / "tools" / "setup.sh").read_text()
    deps_part = script[:script.index('if [ "$deps_only" -eq 1 ]')]
    torch = deps_part.index("pip\" install --disable-pip-version-check -q torch==2.13.0")
    assert torch < deps_part.index("-r requirements.txt")
    assert not re.search(r"^torch\b", (ROOT / "requirements.txt").read_text(), re.MULTILINE)  # no second pin
    steps = " ".join(rest for _, rest in _instructions())
    assert "torch" not in steps.replace("torch==2.13.0", ""), "the image installs torch only through setup.sh"


def _pattern_regex(pattern: str) -> str:
    """A .dockerignore pattern as a regex: '*' and '?' stay inside one folder name, '**' spans folders."""
    regex, i, p = "", 0, pattern.strip("/")
    while i < len(p):
        if p.startswith("**/", i):
            regex, i = regex + "(?:.*/)?", i + 3
        elif p.startswith("**", i):
            regex, i = regex + ".*", i + 2
        else:
            regex, i = regex + {"*": "[^/]*", "?": "[^/]"}.get(p[i], re.escape(p[i])), i + 1
    return regex


def _ignored(path: str, patterns: List[str]) -> bool:
    """Whether Docker leaves ``path`` out of the context: a pattern matches it or a folder above it."""
    parts = path.split("/")
    prefixes = ["/".join(parts[:n]) for n in range(1, len(parts) + 1)]
    return any(re.fullmatch(_pattern_regex(p), prefix) for p in patterns for prefix in prefixes)


def test_dockerignore_keeps_host_outputs_out_and_the_source_in() -> None:
    lines = (ROOT / ".dockerignore").read_text().splitlines()
    patterns = [line.strip() for line in lines if line.strip() and not line.startswith("#")]
    assert not any(p.startswith("!") for p in patterns), patterns
    for generated in (".venv/bin/python3", "runs/mission/summary.json", "catkin_ws/build/CMakeCache.txt",
                      "catkin_ws/devel/setup.bash", "catkin_ws/install/setup.bash", "catkin_ws/logs/build.log",
                      ".git/HEAD", ".pytest_cache/README.md", "tools/__pycache__/mission.cpython-311.pyc",
                      "catkin_ws/src/drone_ml_main/src/drone_ml_main/__pycache__/params.cpython-311.pyc",
                      "catkin_ws/src/gazebo_msgs/CATKIN_IGNORE"):
        assert _ignored(generated, patterns), f"{generated} would be sent to the Docker build"
    for needed in ("Makefile", "requirements.txt", "tools/setup.sh", "tools/debian-packages.txt",
                   "catkin_ws/src/drone_ml_main/package.xml", "catkin_ws/src/drone_ml_main/config/agents/rl.zip",
                   "catkin_ws/src/drone_ml_main/segmentation_model/model/unet_weights.pt",
                   "catkin_ws/src/uav_sim_bridge/launch/mavros_posix_sitl_CUSTOM.launch", "tests/test_docker.py"):
        assert (ROOT / needed).exists() and not _ignored(needed, patterns), f"{needed} left out of the image"


def test_vnc_has_a_password_and_is_published_on_loopback_only() -> None:
    script = (ROOT / "docker" / "with_vnc.sh").read_text()
    assert "-rfbauth" in script and "-nopw" not in script, "x11vnc must ask for the password"
    assert "EXPOSE 5900" in [f"{w} {rest}" for w, rest in _instructions()]
    commands = "\n".join(re.findall(r"```bash\n(.*?)```", (ROOT / "docker" / "README.md").read_text(), re.DOTALL))
    published = re.findall(r"-p\s+(\S+)", commands)  # every port its docker run commands publish
    assert published and all(p.startswith("127.0.0.1:") for p in published), published
    assert "-p 127.0.0.1:5900:5900" in (ROOT / "docs" / "ros-interface.md").read_text()  # its "In Docker"


def _fake_docker(tmp_path: Path, info_rc: int, run_rc: int = 0) -> Path:
    """A `docker` on PATH that logs its arguments; `docker info` exits info_rc (1: no engine), `docker run` run_rc."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    fake = bin_dir / "docker"
    fake.write_text(f"""#!/bin/sh
echo "$*" >> {tmp_path / 'calls'}
case "$1" in
  info) [ {info_rc} -eq 0 ] || echo "Cannot connect to the Docker daemon at unix:///var/run/docker.sock." >&2
        exit {info_rc} ;;
  run) exit {run_rc} ;;
esac
""")
    fake.chmod(0o755)
    return bin_dir


def _docker_test(tmp_path: Path, bin_dir: Path, **extra_env: str) -> subprocess.CompletedProcess:
    env = {name: value for name, value in os.environ.items() if name != "DOCKER_BASE"}
    env.update(PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}", **extra_env)
    return subprocess.run(["make", "-s", "docker-test"], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=60)


def _calls(tmp_path: Path) -> List[str]:
    return (tmp_path / "calls").read_text().splitlines()


def test_docker_test_skips_with_a_message_without_an_engine(tmp_path: Path) -> None:
    out = _docker_test(tmp_path, _fake_docker(tmp_path, info_rc=1))
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.splitlines()[0] == SKIP_MESSAGE, out.stdout
    assert "docker info said: Cannot connect to the Docker daemon" in out.stdout
    assert _calls(tmp_path) == ["info"]  # nothing built, nothing run


@pytest.mark.parametrize("run_rc", [0, 2])
def test_docker_test_builds_then_runs_make_test_where_an_engine_answers(tmp_path: Path, run_rc: int) -> None:
    out = _docker_test(tmp_path, _fake_docker(tmp_path, info_rc=0, run_rc=run_rc))
    assert _calls(tmp_path) == ["info", "build -f docker/Dockerfile -t agri-uav .", "run --rm agri-uav make test"]
    assert (out.returncode == 0) == (run_rc == 0), out.stdout + out.stderr  # a failing suite fails docker-test
    assert SKIP_MESSAGE not in out.stdout


def test_the_base_image_is_debian_bookworm_unless_docker_base_names_another(tmp_path: Path) -> None:
    steps = _instructions()
    assert steps[:2] == [("ARG", "BASE=debian:bookworm"), ("FROM", "${BASE}")], steps[:2]
    out = _docker_test(tmp_path, _fake_docker(tmp_path, info_rc=0), DOCKER_BASE="agri-uav-base:bookworm")
    assert out.returncode == 0, out.stdout + out.stderr
    assert _calls(tmp_path)[1] == "build --build-arg BASE=agri-uav-base:bookworm -f docker/Dockerfile -t agri-uav .", \
        _calls(tmp_path)
    assert "on agri-uav-base:bookworm" in out.stdout, out.stdout


def test_the_local_base_script_refuses_to_start_without_debootstrap(tmp_path: Path) -> None:
    out = subprocess.run(["/bin/bash", str(ROOT / "docker" / "local_base.sh")], env={"PATH": str(tmp_path)},
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 2, out.stdout + out.stderr
    assert "debootstrap is missing" in out.stderr, out.stderr
