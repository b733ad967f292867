"""``agri-uav``: one command for the workspace's runs, each subcommand the ``main(argv)`` of one module.

Usage: ``agri-uav COMMAND [SUBCOMMAND] [ARGS...]``; ``agri-uav`` alone (or ``--help``) lists them, and
``agri-uav COMMAND --help`` prints that command's own options. The Make targets are aliases of these (docs/cli.md
maps each to its command), and ROS must be sourced as for them (``source catkin_ws/devel/setup.bash``).

The registry :data:`COMMANDS` is the one home of the names; :data:`MOVED` maps each script path this tool
replaced to its command, for the scripts left in tools/ and benchmark/ that still run it with a notice for one
release (docs/CHANGELOG.md has the table).
"""
from __future__ import annotations

import difflib
import importlib
import os
import sys
from typing import Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple, Union


class Command(NamedTuple):
    """One subcommand: ``target`` is "module:function", a function taking argv and returning an exit code (or
    None for 0)."""

    target: str
    help: str


Group = Dict[str, Command]

COMMANDS: Dict[str, Union[Command, Group]] = {
    "mission": Command("agri_uav.mission:main", "one mission: summary.json, legs, the bag and plots in --out"),
    "flight-demo": Command("agri_uav.demo:main", "the basic flight only: takeoff, hover, land through Commander"),
    "goldens": Command("agri_uav.goldens:main", "fly the golden missions: `check` (compare) or `record` (anew)"),
    "ablation": Command("agri_uav.ablation:main", "thesis mode, the default and the default minus each switch"),
    "replay-rules": Command("agri_uav.reach_rules_replay:main",
                            "replay recorded missions' debug streams under other reach rules"),
    "bench": {
        "all": Command("agri_uav.benchmark:main", "every speed/quality figure in one run (runs/benchmark.json)"),
        "missions": Command("agri_uav.benchmark_missions:main", "N evaluation seeds per case, side by side"),
        "sim-rtf": Command("agri_uav.sim_rtf:main", "the bridge's real-time factor and CPU by process"),
        "render": Command("agri_uav.render_bench:main", "camera frame cost along a flight line, both renderers"),
        "render-compare": Command("uav_sim_bridge.fast_render:main",
                                  "fast renderer against TinyRenderer over many poses: max/mean differences"),
        "rl": Command("drone_ml_main.rl.bench:main", "fast-env episodes/s and dqn_thesis training time"),
        "peer": Command("agri_uav.peer_bench:main", "the bridge beside PyFlyt 0.29 (its own venv), one run"),
    },
    "rl": {
        "train": Command("agri_uav.cli:rl_train", "train a target-order agent (--env ros: in the simulator)"),
        "eval": Command("agri_uav.cli:rl_eval", "nearest/optimal/rl/dqn_thesis on the same episodes"),
        "travel-model": Command("drone_ml_main.rl.travel_model:main", "fit/check config/travel_model.json"),
    },
    "seg": {
        "dataset": Command("drone_ml_main.segmentation.dataset:main", "render the sim-labelled data set"),
        "train": Command("drone_ml_main.segmentation.train:main", "train a U-Net (table 3.1)"),
        "eval": Command("drone_ml_main.segmentation.evaluate:main", "IoU, recall, ms/frame on held-out scenes"),
    },
    "plots": Command("drone_ml_main.results.plots:main", "thesis chapter-6 figures from a mission bag"),
    "rviz": Command("drone_ml_main.results.rviz_capture:main", "open rviz on a running mission, or capture it"),
    "px4-params": Command("agri_uav.gen_px4_params:main", "regenerate config/px4_parameters.json from PX4"),
    "px4-sitl-defaults": Command("agri_uav.gen_px4_sitl_defaults:main",
                                 "regenerate config/px4_sitl_defaults.json from PX4's SITL startup"),
    "interfaces": Command("agri_uav.interface_packages:main",
                          "choose the workspace's or the system's interface packages (make setup runs it)"),
}

# old script (relative to the checkout) -> (the command that replaces it, the function it runs)
MOVED: Dict[str, Tuple[str, str]] = {
    "tools/mission.py": ("mission", "agri_uav.mission:main"),
    "tools/demo.py": ("flight-demo", "agri_uav.demo:main"),
    "tools/goldens.py": ("goldens", "agri_uav.goldens:main"),
    "tools/ablation.py": ("ablation", "agri_uav.ablation:main"),
    "tools/reach_rules_replay.py": ("replay-rules", "agri_uav.reach_rules_replay:main"),
    "tools/benchmark.py": ("bench all", "agri_uav.benchmark:main"),
    "tools/benchmark_missions.py": ("bench missions", "agri_uav.benchmark_missions:main"),
    "benchmark/sim_rtf.py": ("bench sim-rtf", "agri_uav.sim_rtf:main"),
    "benchmark/render_bench.py": ("bench render", "agri_uav.render_bench:main"),
    # MODULE ARGS: `rl train|eval --env ros` passes its module itself
    "tools/rl_ros.py": ("rl train/eval --env ros", "agri_uav.rl_ros:main"),
    "tools/gen_px4_params.py": ("px4-params", "agri_uav.gen_px4_params:main"),
    "tools/gen_px4_sitl_defaults.py": ("px4-sitl-defaults", "agri_uav.gen_px4_sitl_defaults:main"),
    "tools/interface_packages.py": ("interfaces", "agri_uav.interface_packages:main"),
}


def resolve(target: str) -> Callable[[List[str]], Optional[int]]:
    """The function of a "module:function" target, imported now (so a command imports only what it needs)."""
    module, _, function = target.partition(":")
    return getattr(importlib.import_module(module), function)


def _ros_env(argv: Sequence[str]) -> bool:
    """``--env ros`` (or ``--env=ros``) among the arguments: the run goes to the simulator (agri_uav.rl_ros)."""
    args = list(argv)
    return "--env=ros" in args or any(a == "--env" and b == "ros" for a, b in zip(args, args[1:]))


def rl_train(argv: List[str]) -> Optional[int]:
    """``agri-uav rl train``: drone_ml_main.rl.train, or with ``--env ros`` agri_uav.rl_ros's simulators."""
    return _rl("rl.train", argv)


def rl_eval(argv: List[str]) -> Optional[int]:
    """``agri-uav rl eval``: drone_ml_main.rl.evaluate, or with ``--env ros`` agri_uav.rl_ros's simulators."""
    return _rl("rl.evaluate", argv)


def _rl(module: str, argv: List[str]) -> Optional[int]:
    if _ros_env(argv):
        from agri_uav import rl_ros

        return rl_ros.main([module, *argv])
    return resolve(f"drone_ml_main.{module}:main")(argv)


def usage() -> str:
    """The list of commands (``agri-uav --help``)."""
    lines = [__doc__.split("\n\n")[1].strip(), "", "commands:"]
    for name, entry in COMMANDS.items():
        if isinstance(entry, Command):
            lines.append(f"  {name:28s} {entry.help}")
            continue
        for sub, command in entry.items():
            lines.append(f"  {name + ' ' + sub:28s} {command.help}")
    return "\n".join(lines)


def _refuse(what: str, word: str, choices: Sequence[str]) -> int:
    near = difflib.get_close_matches(word, choices, n=1)
    hint = f" (did you mean '{near[0]}'?)" if near else ""
    print(f"agri-uav: unknown {what} '{word}'{hint}; one of: {', '.join(choices)}", file=sys.stderr)
    return 2


def lookup(argv: Sequence[str]) -> Union[int, tuple]:
    """(command words, Command, the rest of argv) for ``argv``; an exit code when it names no command (the usage
    printed: 0 for --help, 2 for a wrong or missing word)."""
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage(), file=sys.stdout if argv else sys.stderr)
        return 0 if argv else 2
    entry = COMMANDS.get(argv[0])
    if entry is None:
        return _refuse("command", argv[0], list(COMMANDS))
    if isinstance(entry, Command):
        return (argv[0],), entry, list(argv[1:])
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(f"agri-uav {argv[0]}: one of " + ", ".join(f"{s} ({c.help})" for s, c in entry.items()),
              file=sys.stdout if len(argv) > 1 else sys.stderr)
        return 0 if len(argv) > 1 else 2
    if argv[1] not in entry:
        return _refuse(f"'{argv[0]}' subcommand", argv[1], list(entry))
    return (argv[0], argv[1]), entry[argv[1]], list(argv[2:])


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The ``agri-uav`` console script: run the named command's function with the rest of the arguments.

    :param argv: the words after ``agri-uav`` (default sys.argv[1:]).
    :return: the command's exit code (None counts as 0).
    """
    found = lookup(list(sys.argv[1:] if argv is None else argv))
    if isinstance(found, int):
        return found
    words, command, rest = found
    program, sys.argv[0] = sys.argv[0], "agri-uav " + " ".join(words)  # the command's argparse usage names it
    try:
        code = resolve(command.target)(rest)
    except SystemExit as stop:  # argparse's exit (2, or 0 after --help), or sys.exit in the command
        code = stop.code if stop.code is None or isinstance(stop.code, int) else 1
        if code != stop.code:  # sys.exit("message"): the message is the error
            print(stop.code, file=sys.stderr)
    finally:
        sys.argv[0] = program
    return 0 if code is None else int(code)


def run_moved(script: str) -> int:
    """What a script this tool replaced runs: a notice naming the command, then its function with the arguments.

    :param script: the old script's ``__file__``.
    """
    checkout = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    relative = os.path.relpath(os.path.abspath(script), checkout)
    if relative not in MOVED:
        print(f"agri-uav: {relative} is not one of the moved scripts ({', '.join(MOVED)}); run `agri-uav --help`",
              file=sys.stderr)
        return 2
    command, target = MOVED[relative]
    print(f"{relative} is now `agri-uav {command}` (docs/CHANGELOG.md); running that", file=sys.stderr)
    code = resolve(target)(sys.argv[1:])
    return 0 if code is None else int(code)
