"""rviz with config/mission.rviz, on the user's display or headless on Xvfb, and screenshots of it.

Command line (`make rviz`; `python -m drone_ml_main.results.rviz_capture --help`):
    python -m drone_ml_main.results.rviz_capture open [--master URI] [--ns NS]  rviz + markers on $DISPLAY until closed
    python -m drone_ml_main.results.rviz_capture shot OUT [--master URI] [--ns NS] [--times 5 20 ...|--interval S
        --count N]
    python -m drone_ml_main.results.rviz_capture check PNG                    exit 0 when the camera panels show content
    python -m drone_ml_main.results.rviz_capture replay --bag BAG [--rate R] [--start S] [--loop]
        a mission's bag played (--clock, use_sim_time) into rviz on $DISPLAY, against a fresh master, until closed
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path
from typing import Dict, Optional, Sequence

from drone_ml_main.results.rviz.images import camera_panels_have_content, image_has_content
from drone_ml_main.results.rviz.replay import BagReplay
from drone_ml_main.results.rviz.supervisor import RvizCapture, capture
from drone_ml_main.results.rviz.window import window_state_hex

PROG = "python -m drone_ml_main.results.rviz_capture"
NS_HELP = "the mission's namespace (mission.launch ns; default: $ROS_NAMESPACE, else the root)"


def _env_with_master(master: Optional[str]) -> Dict[str, str]:
    env = dict(os.environ)
    if master:
        env["ROS_MASTER_URI"] = master
    env.setdefault("ROS_MASTER_URI", "http://localhost:11311")
    return env


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p_open = sub.add_parser("open", help="rviz with mission.rviz (and the markers node) on $DISPLAY until closed")
    p_open.add_argument("--master", help="ROS_MASTER_URI of the running mission (default: $ROS_MASTER_URI)")
    p_open.add_argument("--no-markers", action="store_true")
    p_open.add_argument("--ns", default=None, help=NS_HELP)
    p_shot = sub.add_parser("shot", help="headless screenshots of a running mission")
    p_shot.add_argument("out")
    p_shot.add_argument("--master")
    p_shot.add_argument("--times", type=float, nargs="+")
    p_shot.add_argument("--interval", type=float, default=10.0)
    p_shot.add_argument("--count", type=int, default=3)
    p_shot.add_argument("--display", help="X display to use (default: a private Xvfb)")
    p_shot.add_argument("--ns", default=None, help=NS_HELP)
    p_check = sub.add_parser("check", help="exit 0 when the camera and mask panels of a screenshot show content")
    p_check.add_argument("png")
    sub.add_parser("state", help="print the QMainWindow State hex for mission.rviz")
    p_replay = sub.add_parser("replay", help="a mission's bag played into rviz on $DISPLAY until rviz is closed")
    p_replay.add_argument("--bag", required=True, type=Path, help="the mission's bag (OUT/mission.bag)")
    p_replay.add_argument("--rate", type=float, default=1.0, help="rosbag play's rate (default 1)")
    p_replay.add_argument("--start", type=float, default=0.0, help="s into the bag to start at")
    p_replay.add_argument("--loop", action="store_true", help="play the bag again and again")
    p_replay.add_argument("--master", help="play into this running master (default: a fresh one of its own)")
    p_replay.add_argument("--ns", default=None, help="the mission's namespace (default: the bag's)")
    p_replay.add_argument("--no-markers", action="store_true", help="without the mission_markers node")
    p_replay.add_argument("--out", type=Path, default=None,
                          help="folder of rviz.log and rosbag_play.log (default $ROS_LOG_DIR or /tmp, rviz_replay)")
    return parser


def _stop_on_signals() -> None:
    def interrupt(signum, frame):  # SIGINT (also when started ignored) and SIGTERM: stop rviz and the node
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)


def _check(args: argparse.Namespace) -> int:
    result = camera_panels_have_content(Path(args.png))
    whole = image_has_content(Path(args.png))
    print(f"whole screen: {'content' if whole else 'BLANK'}; " +
          ", ".join(f"{k}: {'content' if v else 'BLANK'}" for k, v in result.items()))
    return 0 if whole and all(result.values()) else 1


def _open(args: argparse.Namespace) -> int:
    env = _env_with_master(args.master)
    if not env.get("DISPLAY"):
        print("rviz_capture open: no $DISPLAY (use `shot` for headless screenshots)", file=sys.stderr)
        return 2
    cap = RvizCapture(Path(os.environ.get("ROS_LOG_DIR", "/tmp")) / "rviz_open", env=env,
                      markers=not args.no_markers, headless=False, settle_s=0.0, ns=args.ns)
    _stop_on_signals()
    try:
        cap.start(timeout=120.0)
        print(f"rviz running (master {env['ROS_MASTER_URI']}); close its window or Ctrl-C to stop")
        while cap.alive():
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    except RuntimeError as exc:
        print(f"rviz_capture: {exc}", file=sys.stderr)
        return 1
    finally:
        cap.stop()
    return 0


def _shot(args: argparse.Namespace) -> int:
    env = _env_with_master(args.master)
    if args.display is None:
        env.pop("DISPLAY", None)  # a private Xvfb
    try:
        shots = capture(Path(args.out), display=args.display, times=args.times, interval=args.interval,
                        count=args.count, env=env, headless=args.display is None, ns=args.ns)
    except RuntimeError as exc:
        print(f"rviz_capture: {exc}", file=sys.stderr)
        return 1
    for s in shots:
        print(f"{s}: {'content' if image_has_content(s) else 'BLANK'}")
    return 0 if shots else 1


def _replay(args: argparse.Namespace) -> int:
    if not args.bag.is_file():
        print(f"rviz_capture replay: no bag at {args.bag}", file=sys.stderr)
        return 2
    env = _env_with_master(args.master)
    if not env.get("DISPLAY"):
        print("rviz_capture replay: no $DISPLAY", file=sys.stderr)
        return 2
    out = args.out or Path(os.environ.get("ROS_LOG_DIR", "/tmp")) / "rviz_replay"
    replay = BagReplay(args.bag, out, env=env, own_master=args.master is None, ns=args.ns, headless=False,
                       markers=not args.no_markers, settle_s=0.0)
    _stop_on_signals()
    try:
        replay.start(timeout=120.0)
        replay.play(args.start, rate=args.rate, loop=args.loop, wait=False)
        print(f"playing {args.bag} into rviz (master {replay.env['ROS_MASTER_URI']}); close rviz or Ctrl-C to stop")
        while replay.alive():
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    except (RuntimeError, FileNotFoundError) as exc:
        print(f"rviz_capture: {exc}", file=sys.stderr)
        return 1
    finally:
        replay.stop()
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = _parser().parse_args(list(argv) if argv is not None else None)
    if args.cmd == "state":
        print(window_state_hex())
        return 0
    return {"check": _check, "open": _open, "shot": _shot, "replay": _replay}[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main())
