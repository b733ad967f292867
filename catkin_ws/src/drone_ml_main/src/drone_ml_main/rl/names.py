"""The names of the target-order policies and shipped agents, in one home, importable without torch (the mission
tool checks a POLICY= before anything heavy loads; rl.policies builds them)."""
from __future__ import annotations

from typing import Tuple

POLICY_NAMES: Tuple[str, ...] = ("nearest", "optimal", "rl", "dqn_thesis")
"""The policies an evaluation runs unless told otherwise."""
AGENT_POLICIES: Tuple[str, ...] = ("rl", "dqn_thesis", "dqn_thesis_ros")
"""The shipped agents (config/agents/<name>.zip with its SHA-256 beside it)."""
KNOWN_POLICIES: Tuple[str, ...] = POLICY_NAMES + tuple(a for a in AGENT_POLICIES if a not in POLICY_NAMES)
"""Every name :func:`drone_ml_main.rl.policies.make_policy` takes."""
