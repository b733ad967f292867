"""tools/check_os.sh, which tools/setup.sh runs before it installs anything: Debian 12 goes on; any other system
is told what is supported and pointed to the Docker image, and stops setup (unless AGRI_UAV_ALLOW_OS=1). Run on
fake os-release files."""
from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path
from typing import Optional

import pytest


ROOT = Path(__file__).resolve().parents[1]
CHECK = ROOT / "tools" / "check_os.sh"
DOCKER_BUILD = "docker build -f docker/Dockerfile -t agri-uav ."

DEBIAN_12 = ('PRETTY_NAME="Debian GNU/Linux 12 (bookworm)"\nNAME="Debian GNU/Linux"\nVERSION_ID="12"\n'
             'VERSION="12 (bookworm)"\nVERSION_CODENAME=bookworm\nID=debian\n')
UBUNTU_22 = ('PRETTY_NAME="Ubuntu 22.04.4 LTS"\nNAME="Ubuntu"\nVERSION_ID="22.04"\nID=ubuntu\nID_LIKE=debian\n'
             'VERSION_CODENAME=jammy\n')
DEBIAN_11 = 'PRETTY_NAME="Debian GNU/Linux 11 (bullseye)"\nVERSION_ID="11"\nID=debian\n'
DEBIAN_SID = 'PRETTY_NAME="Debian GNU/Linux trixie/sid"\nID=debian\n'  # testing and sid have no VERSION_ID


def check(tmp_path: Path, text: Optional[str], allow: Optional[str] = None) -> subprocess.CompletedProcess:
    """tools/check_os.sh on an os-release holding ``text`` (None: a path that does not exist).

    :param tmp_path: where the fake os-release goes.
    :param text: its content.
    :param allow: AGRI_UAV_ALLOW_OS for the run (None: unset, whatever the calling shell has).
    """
    path = tmp_path / "os-release"
    if text is not None:
        path.write_text(text)
    env = {k: v for k, v in os.environ.items() if k != "AGRI_UAV_ALLOW_OS"}
    if allow is not None:
        env["AGRI_UAV_ALLOW_OS"] = allow
    return subprocess.run(["bash", str(CHECK), str(path)], capture_output=True, text=True, env=env, timeout=30)


@pytest.mark.parametrize("text", [DEBIAN_12, "ID='debian'\nVERSION_ID='12'\n"], ids=["double quotes", "single"])
def test_debian_12_goes_on_silently(tmp_path, text):
    out = check(tmp_path, text)
    assert (out.returncode, out.stdout, out.stderr) == (0, "", "")


@pytest.mark.parametrize("text,name", [(UBUNTU_22, "Ubuntu 22.04.4 LTS"), (DEBIAN_11, "Debian GNU/Linux 11"),
                                       (DEBIAN_SID, "Debian GNU/Linux trixie/sid"), (None, "an unknown system")],
                         ids=["ubuntu 22.04", "debian 11", "debian sid", "no os-release"])
def test_another_system_is_refused_with_what_is_supported_and_the_docker_image(tmp_path, text, name):
    out = check(tmp_path, text)
    assert out.returncode == 1 and out.stdout == "", out
    assert f"this is {name}" in out.stderr, out.stderr
    for said in ("Debian 12 (bookworm)", "tools/debian-packages.txt", 'README, "In Docker"', DOCKER_BUILD,
                 "AGRI_UAV_ALLOW_OS=1"):
        assert said in out.stderr, (said, out.stderr)


def test_the_override_goes_on_with_a_warning_and_only_when_it_is_1(tmp_path):
    out = check(tmp_path, UBUNTU_22, allow="1")
    assert out.returncode == 0 and "not supported" in out.stderr and "Ubuntu 22.04.4 LTS" in out.stderr, out
    assert check(tmp_path, UBUNTU_22, allow="0").returncode == 1
    assert check(tmp_path, UBUNTU_22, allow="yes").returncode == 1


def test_the_machine_running_this_is_what_check_os_says(tmp_path):
    """The real /etc/os-release: check_os.sh agrees with Python's reading of it."""
    fields = dict(re.findall(r'^(\w+)="?([^"\n]*)"?$', Path("/etc/os-release").read_text(), re.MULTILINE))
    supported = fields.get("ID") == "debian" and fields.get("VERSION_ID") == "12"
    out = subprocess.run(["bash", str(CHECK)], capture_output=True, text=True, timeout=30,
                         env={k: v for k, v in os.environ.items() if k != "AGRI_UAV_ALLOW_OS"})
    assert out.returncode == (0 if supported else 1), out


def test_setup_checks_the_system_before_it_installs_anything():
    script = (ROOT / "tools" / "setup.sh").read_text()
    call = script.index('bash "$root/tools/check_os.sh" /etc/os-release')
    assert call < script.index("apt-get") and call < script.index("pip\" install"), "check_os.sh runs too late"
    assert "set -euo pipefail" in script[:call]  # its exit status stops setup


def test_the_docker_image_has_check_os_for_its_dependency_layer():
    """The image runs `tools/setup.sh --deps` before it copies the source: check_os.sh must be copied with it."""
    text = re.sub(r"\\\n", " ", (ROOT / "docker" / "Dockerfile").read_text())
    lines = [" ".join(line.split()) for line in text.splitlines() if not line.strip().startswith("#")]
    deps = next(i for i, line in enumerate(lines) if re.match(r"RUN .*tools/setup\.sh --deps", line))
    copied = " ".join(line for line in lines[:deps] if line.startswith("COPY "))
    assert "tools/check_os.sh" in copied, "docker/Dockerfile copies no tools/check_os.sh before setup.sh --deps"
