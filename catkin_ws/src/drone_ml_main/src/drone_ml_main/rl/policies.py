"""Target-order policies selectable by name: ``nearest``, ``optimal``, ``rl``, ``dqn_thesis``, ``dqn_thesis_ros``.

Every policy maps an observation (the flattened state_cam of :mod:`drone_ml_main.rl.rewards`: targ_LOC rows in m with
reached rows [100, 100], then the UAV x, y in m) to the targ_LOC row to reach next::

    policy = make_policy("optimal")
    policy.reset()                 # at the start of every episode (also detected from the observations)
    action = policy.act(obs)       # int in 0..4

- ``nearest`` (thesis 5.3): the nearest target not yet reached (:func:`drone_ml_main.control.guidance.nearest_target`).
- ``optimal``: the exact best order under the travel-time model (all 5! = 120 orders from the start point and
  start_yaw, vectorised), executed step by step; re-planned from the current position when the observation departs
  from the plan. The heading (not in the observation) is tracked: start_yaw at the episode start, then the bearing
  of the last move of the UAV.
- ``rl``: the shipped better agent (config/agents/rl.zip, MaskablePPO, reached targets masked).
- ``dqn_thesis``: the shipped DQN of the thesis setting (config/agents/dqn_thesis.zip), trained in the fast env.
- ``dqn_thesis_ros``: the same DQN trained as the thesis trained it, 600 episodes in the full simulator
  (config/agents/dqn_thesis_ros.zip, ``make train-rl AGENT=dqn_thesis ENV=ros``); selectable by name, not among the
  default policies of an evaluation (:data:`POLICY_NAMES`).

An agent zip is code: loading it unpickles what is inside. A shipped agent is checked against the SHA-256 recorded
next to it (``<agent>.zip.sha256``, ``sha256sum`` format) and refused when it differs or none is recorded; any
other agent loads with a logged note that it runs as trusted code. The hash covers the zip, not the metadata JSON
beside it, and proves the bytes are the recorded ones, not who recorded them. The metadata's ``*_class`` values
name classes in text; they are looked up in :data:`AGENT_METADATA_CLASSES`, the classes the project saves, and
anything else is refused (:class:`AgentMetadataError`) without importing anything.

:class:`TargetFeatures` is the feature extractor of the ``rl`` agent's networks (positions relative to the UAV,
distances, reached flags, target-to-target distances, scaled to ~1).
"""
from __future__ import annotations

import hashlib
import itertools
import json
import logging
import math
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from drone_ml_main import params as _params
from drone_ml_main import protocol
from drone_ml_main.atomic_io import atomic_write_bytes
from drone_ml_main.control.guidance import nearest_target
from drone_ml_main.memory.allocation import TARG_LOC_EMPTY, free_mask
from drone_ml_main.memory.target_memory import REACHED_FLAG
from drone_ml_main.params import PACKAGE_DIR
from drone_ml_main.rl import rewards as rw
from drone_ml_main.rl.travel_model import MIN_LEG_DISTANCE_M, TravelModel
from drone_ml_main.rl.travel_model import load as load_travel_model


# the names' one home is rl.names (no torch); re-exported here, where they are built
from drone_ml_main.rl.names import AGENT_POLICIES, KNOWN_POLICIES, POLICY_NAMES  # noqa: E402,F401
DEFAULT_AGENTS_DIR: Path = PACKAGE_DIR / "config" / "agents"
FEATURE_SCALE_M = 20.0
"""m, length scale of :class:`TargetFeatures` (about the size of the target area)."""
SAME_SCENARIO_TOLERANCE_M = 2.5
"""m, a target row moving more than this between two observations means a new episode: more than the drift of a
targ_LOC estimate in the ROS simulation, and cubes_toll, the least a new layout differs by."""

_log = logging.getLogger(__name__)


def agent_path(name: str, agents_dir: Optional[Union[str, Path]] = None) -> Path:
    """config/agents/<name>.zip (or under ``agents_dir``)."""
    return Path(agents_dir if agents_dir is not None else DEFAULT_AGENTS_DIR) / f"{name}.zip"


def agent_metadata_path(name: str, agents_dir: Optional[Union[str, Path]] = None) -> Path:
    """config/agents/<name>.json: algorithm, hyperparameters, seed and training summary written by rl_train."""
    return Path(agents_dir if agents_dir is not None else DEFAULT_AGENTS_DIR) / f"{name}.json"


class AgentIntegrityError(ValueError):
    """A shipped agent zip differs from its recorded SHA-256 (or has none): it is not unpickled. A ValueError, as
    every unusable input file of the package is (CheckpointError, ParamFileError): a node stops on it with one line."""


class AgentMetadataError(ValueError):
    """Agent metadata naming a class outside :data:`AGENT_METADATA_CLASSES` (or malformed where classes are
    named): nothing it names is imported and the agent is not loaded. A ValueError, as AgentIntegrityError."""


def agent_hash_path(zip_path: Union[str, Path]) -> Path:
    """<agent>.zip.sha256 next to the zip: its SHA-256 as ``sha256sum`` writes it."""
    zip_path = Path(zip_path)
    return zip_path.with_name(zip_path.name + ".sha256")


def file_sha256(path: Union[str, Path]) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def record_agent_hash(zip_path: Union[str, Path]) -> Path:
    """Write <agent>.zip.sha256 for a zip (for an agent meant to ship); returns its path."""
    zip_path = Path(zip_path)
    return atomic_write_bytes(agent_hash_path(zip_path), f"{file_sha256(zip_path)}  {zip_path.name}\n".encode())


def _is_shipped(zip_path: Path) -> bool:
    """An agent of :data:`AGENT_POLICIES` in config/agents, or any zip with a recorded hash next to it."""
    in_package = zip_path.resolve().parent == DEFAULT_AGENTS_DIR.resolve() and zip_path.stem in AGENT_POLICIES
    return in_package or agent_hash_path(zip_path).exists()


def verify_agent(zip_path: Union[str, Path]) -> None:
    """Refuse a shipped agent whose bytes are not the ones recorded; note that any other agent is trusted code.

    :param zip_path: the agent zip about to be unpickled
    :raises AgentIntegrityError: naming the file, when a shipped agent's SHA-256 differs or none is recorded
    """
    zip_path = Path(zip_path)
    if not _is_shipped(zip_path):
        _log.warning("loading agent %s: an agent zip is unpickled, i.e. runs as code; load only agents you trust",
                     zip_path)
        return
    hash_path = agent_hash_path(zip_path)
    redo = f"training writes it ({train_command(zip_path.stem)}); for a zip you put there on purpose, record it: " \
           f"(cd {zip_path.parent} && sha256sum {zip_path.name} > {hash_path.name})"
    if not hash_path.exists():
        raise AgentIntegrityError(f"shipped agent {zip_path} has no recorded SHA-256 ({hash_path} is missing), so "
                                  f"it is not unpickled; {redo}")
    recorded = hash_path.read_text(encoding="utf-8").split()
    actual = file_sha256(zip_path)
    if not recorded or recorded[0].lower() != actual:
        raise AgentIntegrityError(f"shipped agent {zip_path} has SHA-256 {actual}, not the "
                                  f"{recorded[0] if recorded else 'empty'} recorded in {hash_path}: refused (an "
                                  f"agent zip is unpickled, i.e. runs as code); {redo}")


class Policy(ABC):
    """Common interface: :meth:`reset` at an episode start, :meth:`act` per step."""

    name: str = "policy"

    def reset(self) -> None:
        """Forget the episode (called before the first act of each episode)."""

    @abstractmethod
    def act(self, obs: Any) -> int:
        """targ_LOC row (0..4) to reach next for the observation ``obs`` (12 floats)."""


class NearestPolicy(Policy):
    """Thesis 5.3: the nearest target not yet reached (row 0 when none is left)."""

    name = "nearest"

    def act(self, obs: Any) -> int:
        state = np.asarray(obs, dtype=np.float64).reshape(protocol.N_TARGETS + 1, 2)
        row = nearest_target(state, state[protocol.N_TARGETS])
        return row if row >= 0 else 0


# --- optimal order ---------------------------------------------------------------------------------------------

def best_order(start_xy: Sequence[float], start_yaw: float, targets: Any,
               model: TravelModel) -> Tuple[Tuple[int, ...], float]:
    """The visiting order of ``targets`` (k, 2) (m) with the least total time under ``model``, and that time (s).

    Exhaustive over all k! orders from ``start_xy`` (m) heading ``start_yaw`` (rad); ties -> the lexicographically
    first order. Indices refer to the rows of ``targets``.
    """
    pts = np.asarray(targets, dtype=np.float64).reshape(-1, 2)
    k = pts.shape[0]
    if k == 0:
        return (), 0.0
    perms = np.array(list(itertools.permutations(range(k))), dtype=np.int64)
    xy = np.broadcast_to(np.asarray(start_xy, dtype=np.float64), (len(perms), 2))
    yaw = np.full(len(perms), float(start_yaw))
    total = np.zeros(len(perms))
    for j in range(k):
        to = pts[perms[:, j]]
        total += model.leg_times(xy, yaw, to)
        delta = to - xy
        moved = np.hypot(delta[:, 0], delta[:, 1]) > MIN_LEG_DISTANCE_M
        yaw = np.where(moved, np.arctan2(delta[:, 1], delta[:, 0]), yaw)
        xy = to
    best = int(np.argmin(total))
    return tuple(int(i) for i in perms[best]), float(total[best])


class OptimalPolicy(Policy):
    """Exact best order under the travel-time model, executed step by step (see the module docstring)."""

    name = "optimal"

    def __init__(self, travel_model: Optional[TravelModel] = None, start_yaw_rad: Optional[float] = None,
                 params: Optional[Dict[str, Any]] = None) -> None:
        self.travel_model = travel_model if travel_model is not None else load_travel_model()
        self.start_yaw_rad = float(start_yaw_rad) if start_yaw_rad is not None else _params.get_rad("start_yaw",
                                                                                                  params)
        self.reset()

    def reset(self) -> None:
        self._plan: Optional[List[int]] = None
        self._last_targets: Optional[np.ndarray] = None
        self._last_reached: Optional[np.ndarray] = None
        self._last_uav: Optional[np.ndarray] = None
        self._last_action: Optional[int] = None
        self._yaw = self.start_yaw_rad

    def _is_new_episode(self, targets: np.ndarray, reached: np.ndarray) -> bool:
        if self._last_targets is None or self._last_reached is None:
            return True
        if int(reached.sum()) < int(self._last_reached.sum()) or np.any(self._last_reached & ~reached):
            return True
        # rows open in both states and holding a position in both (a row emptied by the allocation is no new episode)
        both = (~reached & ~self._last_reached & ~free_mask(targets, TARG_LOC_EMPTY)
                & ~free_mask(self._last_targets, TARG_LOC_EMPTY))
        moved = np.hypot(*(targets[both] - self._last_targets[both]).T)
        return bool(np.any(moved > SAME_SCENARIO_TOLERANCE_M))

    def act(self, obs: Any) -> int:
        targets, reached, uav = rw.split_observation(obs)
        if self._is_new_episode(targets, reached):
            self.reset()
        else:
            assert self._last_reached is not None and self._last_uav is not None
            step = uav - self._last_uav
            if math.hypot(step[0], step[1]) > MIN_LEG_DISTANCE_M:
                self._yaw = math.atan2(step[1], step[0])
            newly = np.flatnonzero(reached & ~self._last_reached)
            if newly.size and (newly.size > 1 or int(newly[0]) != self._last_action):
                self._plan = None  # a target other than the planned one was reached: plan again from here
        self._last_targets, self._last_reached, self._last_uav = targets, reached, uav
        open_rows = [int(r) for r in np.flatnonzero(rw.open_targets(obs))]  # not reached, not an empty row
        if not open_rows:
            self._last_action = 0
            return 0
        remaining = [r for r in self._plan if not reached[r]] if self._plan is not None else []
        if sorted(remaining) != open_rows:
            order, _ = best_order(uav, self._yaw, targets[open_rows], self.travel_model)
            remaining = [open_rows[i] for i in order]
        self._plan = remaining
        self._last_action = remaining[0]
        return remaining[0]


# --- learned agents --------------------------------------------------------------------------------------------

class TargetFeatures(BaseFeaturesExtractor):
    """Observation (12) -> 32 scaled features for the ``rl`` agent's actor and critic.

    Per target: position relative to the UAV / 20 m (0 when reached), distance / 20 m, reached flag; the 10
    target-to-target distances / 20 m (0 when either is reached); the UAV position / 20 m.
    """

    N_FEATURES = 3 * protocol.N_TARGETS + protocol.N_TARGETS + protocol.N_TARGETS * (protocol.N_TARGETS - 1) // 2 + 2

    def __init__(self, observation_space: spaces.Box) -> None:
        super().__init__(observation_space, features_dim=self.N_FEATURES)
        pairs = list(itertools.combinations(range(protocol.N_TARGETS), 2))
        self.register_buffer("_pair_i", th.tensor([i for i, _ in pairs], dtype=th.long), persistent=False)
        self.register_buffer("_pair_j", th.tensor([j for _, j in pairs], dtype=th.long), persistent=False)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        rows = observations.reshape(-1, protocol.N_TARGETS + 1, 2)
        targets, uav = rows[:, : protocol.N_TARGETS], rows[:, protocol.N_TARGETS]
        reached = ((targets[..., 0] == REACHED_FLAG) & (targets[..., 1] == REACHED_FLAG)).float()
        open_ = 1.0 - reached
        rel = (targets - uav[:, None, :]) / FEATURE_SCALE_M * open_[..., None]
        dist = th.linalg.vector_norm(rel, dim=-1)
        pair = targets[:, self._pair_i] - targets[:, self._pair_j]
        pair_open = open_[:, self._pair_i] * open_[:, self._pair_j]
        pair_dist = th.linalg.vector_norm(pair, dim=-1) / FEATURE_SCALE_M * pair_open
        return th.cat([rel.flatten(1), dist, reached, pair_dist, uav / FEATURE_SCALE_M], dim=1)


AGENT_METADATA_CLASSES: Dict[str, type] = {
    "drone_ml_main.rl.policies.TargetFeatures": TargetFeatures,
}
"""The classes an agent's metadata may name, by the dotted name rl.train writes (``policy_kwargs``'
``features_extractor_class``): the ones the project saves. The metadata JSON is unsigned and outside the agent's
SHA-256, so a name is looked up here, never imported; a class that moves keeps its old name here as well, so the
agents saved before keep loading."""


def _algorithm_class(algorithm: str) -> Any:
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import DQN, PPO

    classes = {"MaskablePPO": MaskablePPO, "DQN": DQN, "PPO": PPO}
    if algorithm not in classes:
        raise ValueError(f"unknown agent algorithm {algorithm!r}; known: {', '.join(classes)}")
    return classes[algorithm]


DEFAULT_ALGORITHMS: Dict[str, str] = {"rl": "MaskablePPO", "dqn_thesis": "DQN"}


def train_command(name: str) -> str:
    """The make command that trains agent ``name`` (``<agent>_ros`` is ``<agent>`` trained in the simulator)."""
    if name.endswith("_ros"):
        return f"make train-rl AGENT={name[:-len('_ros')]} ENV=ros WORKERS=2"
    return f"make train-rl AGENT={name}"


def load_agent(name: str, agents_dir: Optional[Union[str, Path]] = None, path: Optional[Union[str, Path]] = None,
               device: str = "cpu") -> Any:
    """The stable-baselines3 model of a shipped agent (``name`` = rl | dqn_thesis, or any trained name).

    The algorithm comes from the agent's metadata JSON (written by rl.train), else from :data:`DEFAULT_ALGORITHMS`.
    FileNotFoundError (with the make command that creates it) when the zip is missing; AgentIntegrityError when a
    shipped agent differs from its recorded SHA-256 (:func:`verify_agent`); AgentMetadataError when its metadata
    names a class outside :data:`AGENT_METADATA_CLASSES`.
    """
    zip_path = Path(path) if path is not None else agent_path(name, agents_dir)
    if not zip_path.exists():
        raise FileNotFoundError(f"agent {name!r} not found at {zip_path}; train it with `{train_command(name)}`")
    verify_agent(zip_path)
    meta_path = zip_path.with_suffix(".json")
    meta: Dict[str, Any] = {}
    if meta_path.exists():
        with open(meta_path, "r", encoding="utf-8") as f:
            meta = json.load(f)
    algorithm = str(meta.get("algorithm", DEFAULT_ALGORITHMS.get(name, "DQN")))
    # The zip pickles policy_kwargs with the features extractor's module path; the metadata names it in text, so
    # an agent keeps loading when that class moves to another module.
    policy_kwargs = meta.get("hyperparameters", {}).get("policy_kwargs")
    custom = {"policy_kwargs": _resolve_classes(policy_kwargs, meta_path)} if policy_kwargs is not None else None
    return _algorithm_class(algorithm).load(str(zip_path), device=device, custom_objects=custom)


def _resolve_classes(kwargs: Any, meta_path: Union[str, Path]) -> Dict[str, Any]:
    """policy_kwargs from agent metadata with every ``*_class`` value ("package.module.Class") resolved through
    :data:`AGENT_METADATA_CLASSES`.

    :param kwargs: the metadata's ``hyperparameters.policy_kwargs``
    :param meta_path: the metadata file, for the error
    :raises AgentMetadataError: naming the file, the key, the class and the allowed ones, before anything is imported
    """
    if not isinstance(kwargs, dict):
        raise AgentMetadataError(f"agent metadata {meta_path}: hyperparameters.policy_kwargs must be an object, "
                                 f"got {type(kwargs).__name__}")
    resolved = dict(kwargs)
    for key, value in kwargs.items():
        if not key.endswith("_class"):
            continue
        if not isinstance(value, str) or value not in AGENT_METADATA_CLASSES:
            raise AgentMetadataError(
                f"agent metadata {meta_path}: policy_kwargs.{key} names {value!r}, not a class the project saves, "
                f"so the agent is not loaded (nothing was imported); allowed: {', '.join(AGENT_METADATA_CLASSES)}")
        resolved[key] = AGENT_METADATA_CLASSES[value]
    return resolved


class AgentPolicy(Policy):
    """A trained stable-baselines3 model acting greedily (deterministic); masked models get the reached mask."""

    def __init__(self, model: Any, name: str) -> None:
        self.model = model
        self.name = name
        self._masked = type(model).__name__ == "MaskablePPO"

    def act(self, obs: Any) -> int:
        x = np.asarray(obs, dtype=np.float32).reshape(rw.OBS_SIZE)
        if self._masked:
            mask = rw.action_mask(x)
            if not mask.any():
                return 0
            action, _ = self.model.predict(x, deterministic=True, action_masks=mask)
        else:
            action, _ = self.model.predict(x, deterministic=True)
        return int(action)


def make_policy(name: str, travel_model: Optional[TravelModel] = None,
                agents_dir: Optional[Union[str, Path]] = None, params: Optional[Dict[str, Any]] = None,
                device: str = "cpu") -> Policy:
    """The policy called ``name`` (one of :data:`KNOWN_POLICIES`); ValueError listing the valid names otherwise.

    ``travel_model`` (default config/travel_model.json) is used by ``optimal``; ``agents_dir`` (default
    config/agents) holds the agents' zips (:data:`AGENT_POLICIES`).
    """
    if name == "nearest":
        return NearestPolicy()
    if name == "optimal":
        return OptimalPolicy(travel_model=travel_model, params=params)
    if name in AGENT_POLICIES:
        return AgentPolicy(load_agent(name, agents_dir, device=device), name)
    raise ValueError(f"unknown policy {name!r}; valid policies: {', '.join(KNOWN_POLICIES)}")
