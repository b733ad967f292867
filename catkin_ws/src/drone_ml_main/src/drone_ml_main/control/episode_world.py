"""RosEpisodeWorld: the :class:`drone_ml_main.control.episode.EpisodeWorld` of the control node over ROS: the
cubes placed through Gazebo's set_model_state (the layout of ``uav_common.scenarios``), the vehicle's true position
through get_model_state (both by :class:`drone_ml_main.control.sim_services.SimulatorServices`), the travel legs
appended to a JSONL file (~legs_log)."""
from __future__ import annotations

import json
from typing import Any, Dict, List, Optional, Tuple

import rospy

from drone_ml_main import params, protocol
from drone_ml_main.control.sim_services import SimulatorServices
from uav_common.scenarios import scenario_positions


class RosEpisodeWorld:
    """The episode's world over ROS: the cubes through Gazebo's set_model_state, the truth through
    get_model_state, the legs into ~legs_log."""

    def __init__(self, sim: SimulatorServices, scenario: str, seed: int, legs_log: str) -> None:
        """:param sim: the simulator's services (cubes, truth). :param scenario: the cube layout's name
        (uav_common.scenarios). :param seed: the layout seed of episode 1. :param legs_log: JSONL file, "" for none."""
        self.sim = sim
        self.scenario = scenario
        self.seed = seed
        self.legs_log = legs_log

    def place_targets(self, episode: int) -> List[Tuple[float, float]]:
        # an RL environment names the episode's layout (ros_env sets RL_scenario_seed before action 100), so every
        # policy of an evaluation flies the same episodes; otherwise seed + episode number
        layout_seed = params.mission_param(protocol.SCENARIO_SEED_PARAM, None)
        if layout_seed is None:
            layout_seed = self.seed + episode - 1
        positions = scenario_positions(self.scenario, int(layout_seed))
        for i, (x, y) in enumerate(positions):
            if not self.sim.setModelPosition(f"target_{i}", x, y):
                rospy.logerr(f"actuate_RL_choice: could not move target_{i}")
        return positions

    def true_uav_xy(self) -> Optional[List[float]]:
        position = self.sim.modelPosition()
        return [round(position[0], 4), round(position[1], 4)] if position is not None else None

    def log_leg(self, leg: Dict[str, Any]) -> None:
        if not self.legs_log:
            return
        try:
            with open(self.legs_log, "a") as f:
                f.write(json.dumps(leg) + "\n")
        except OSError as exc:
            rospy.logwarn_throttle(30.0, f"actuate_RL_choice: cannot log legs to {self.legs_log}: {exc}")

    def log(self, level: str, message: str) -> None:
        (rospy.logwarn if level == "warn" else rospy.loginfo)(f"actuate_RL_choice: {message}")
