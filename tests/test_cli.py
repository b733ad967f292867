"""The agri-uav command: installed into the venv from this checkout, every command and Make alias resolving to a
function, the scripts it replaced still running it with a notice, no module of the project loaded by file path."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Iterator, List, Tuple

import pytest

import agri_uav
from agri_uav import cli

ROOT = Path(__file__).resolve().parents[1]
AGRI_UAV = Path(sys.executable).parent / "agri-uav"  # the console script make setup installs beside the venv python


def _commands() -> Iterator[Tuple[Tuple[str, ...], cli.Command]]:
    for name, entry in cli.COMMANDS.items():
        if isinstance(entry, cli.Command):
            yield (name,), entry
        else:
            for sub, command in entry.items():
                yield (name, sub), command


def _run(argv: List[str], timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(argv, capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def test_the_installed_command_runs_this_checkout() -> None:
    assert AGRI_UAV.is_file() and os.access(AGRI_UAV, os.X_OK), f"{AGRI_UAV} missing: make setup installs it"
    assert agri_uav.ROOT == ROOT, f"agri_uav imported from {agri_uav.ROOT}, not this checkout {ROOT}"
    done = _run([str(AGRI_UAV), "--help"])
    assert done.returncode == 0, done.stderr
    for words, _ in _commands():
        assert " ".join(words) in done.stdout, f"`agri-uav --help` does not list {' '.join(words)}"


@pytest.mark.parametrize("words,command", list(_commands()), ids=lambda v: " ".join(v) if isinstance(v, tuple)
                         else None)
def test_every_command_resolves_to_a_function(words: Tuple[str, ...], command: cli.Command) -> None:
    assert callable(cli.resolve(command.target)), f"agri-uav {' '.join(words)}: {command.target} is not callable"


def test_a_wrong_word_is_refused_with_the_nearest_command(capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["mision"]) == 2
    assert "did you mean 'mission'" in capsys.readouterr().err
    assert cli.main(["bench", "sim_rtf"]) == 2
    assert "did you mean 'sim-rtf'" in capsys.readouterr().err
    assert cli.main([]) == 2 and "commands:" in capsys.readouterr().err
    assert cli.main(["bench"]) == 2 and "missions" in capsys.readouterr().err


def test_rl_runs_go_to_the_simulators_only_with_env_ros() -> None:
    assert cli._ros_env(["--agent", "rl", "--env", "ros"]) and cli._ros_env(["--env=ros"])
    assert not cli._ros_env(["--env", "fast", "--agent", "ros"]) and not cli._ros_env([])


def test_the_command_passes_its_arguments_and_exit_code(capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["goldens", "fly"]) == 2  # the goldens command's own argparse: no such action
    assert "usage: agri-uav goldens" in capsys.readouterr().err, "the usage line names the command"
    assert cli.main(["goldens", "check", "no-such-case"]) == 2, "the command's exit code comes back"
    assert "unknown case(s) no-such-case" in capsys.readouterr().err


def test_every_moved_script_is_a_link_that_runs_its_command() -> None:
    shim = ROOT / "tools" / "moved_script.py"
    for old, (command, target) in cli.MOVED.items():
        path = ROOT / old
        assert path.is_symlink() and path.resolve() == shim, f"{old} should be a link to {shim.name}"
        assert callable(cli.resolve(target)), f"{old}: {target}"
    done = _run([sys.executable, str(ROOT / "tools" / "goldens.py"), "list"])
    assert done.returncode == 0, done.stderr
    assert "tools/goldens.py is now `agri-uav goldens`" in done.stderr
    assert "vineyard_row-10000" in done.stdout, "the moved script ran the command with its arguments"
    lone = _run([sys.executable, str(shim)])
    assert lone.returncode == 2 and "not one of the moved scripts" in lone.stderr


def test_the_changelog_names_the_replacement_of_every_moved_script() -> None:
    text = (ROOT / "docs" / "CHANGELOG.md").read_text()
    for old, (command, _) in cli.MOVED.items():
        assert re.search(rf"`{re.escape(old)}`.*`agri-uav {re.escape(command)}", text), \
            f"docs/CHANGELOG.md's rename table lacks {old} -> agri-uav {command}"


def test_make_targets_call_registered_commands_and_no_script_path() -> None:
    makefile = (ROOT / "Makefile").read_text()
    called = re.findall(r"\$\(AGRI\) ([a-z-]+)(?: ([a-z-]+))?", makefile)
    assert len(called) >= 15, called
    for name, sub in called:
        entry = cli.COMMANDS.get(name)
        assert entry is not None, f"the Makefile calls agri-uav {name}, which is no command"
        if isinstance(entry, dict):
            assert sub in entry, f"the Makefile calls agri-uav {name} {sub}, which is no command"
    assert not re.search(r"(tools|benchmark)/\w+\.py|-m drone_ml_main\.", makefile), \
        "a Make target runs a script or module directly instead of its agri-uav command"


def test_no_module_of_the_project_is_loaded_by_its_file_path() -> None:
    skip = {".venv", "runs", "build", "devel", "install", "logs", ".git", "__pycache__"}
    found = []
    for folder, subfolders, files in os.walk(ROOT):
        subfolders[:] = [s for s in subfolders if s not in skip]
        for path in (Path(folder) / f for f in files if f.endswith(".py")):
            if path != Path(__file__) and "spec_from_file_location" in path.read_text(errors="replace"):
                found.append(str(path.relative_to(ROOT)))
    assert found == [], f"importlib file loaders between the project's modules: {found}"
