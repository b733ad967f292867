"""Node ``start_RL_learning`` (scripts/start_RL_learning.py, thesis 5.2.3): train an agent in the ROS simulation.

Talks to actuate_RL_choice.py through :class:`drone_ml_main.rl.ros_env.RosTargetEnv` (topics RL_choice,
RL_episode_status, BGRcam_state_env_topic; parameter RL_scenario_seed); command line as
``python -m drone_ml_main.rl.train`` (``--agent``, ``--episodes``, ``--seed``, ``--checkpoint-every``, ``--resume``,
...) plus ``--eval-episodes``. A stopped run (Ctrl-C, a simulator gone) leaves a checkpoint and exits 130; the same
command with ``--resume`` continues it.
"""
from __future__ import annotations

import sys
from typing import Iterable, Optional

import rospy

from drone_ml_main import params as _params
from drone_ml_main.rl.train import build_parser, report, run_checked


def main(argv: Optional[Iterable[str]] = None) -> int:
    """scripts/start_RL_learning.py (thesis 5.2.3): train in the ROS simulation, then evaluate the trained agent.

    Needs actuate_RL_choice.py running. Defaults: agent dqn_thesis, env ros, then ``--eval-episodes`` (nep_eval
    = 100) evaluation episodes of nst_eval = 10 steps, written to runs/rl_eval_ros_<agent>.json.
    """
    parser = build_parser("start_RL_learning.py", "ros", "dqn_thesis")
    parser.add_argument("--eval-episodes", type=int, default=_params.get_int("nep_eval"),
                        help="evaluation episodes after training (0: none)")
    args = parser.parse_args(rospy.myargv(list(argv) if argv is not None else sys.argv)[1:])
    result, code = run_checked(args, "start_RL_learning")
    if result is None:
        return code
    report(result)
    if args.eval_episodes > 0:
        from drone_ml_main.rl import evaluate as rl_eval

        rl_eval.evaluate_trained_agent(result.model_path, args.agent, env=args.env, episodes=args.eval_episodes,
                                       seed=args.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
