"""Checkpoints of a training run, so that a long one survives a stop (600 dqn_thesis episodes in the simulator
take hours here: docs/evaluation.md, "Reinforcement learning").

A checkpoint is the agent, its replay buffer (off-policy agents: DQN) and the run's state: the settings it was
started with, the finished episodes' records and the training wall time so far. ``rl.train --resume`` continues
the run from it to the episode (or timestep) budget the run was started with. The agent and its buffer are exactly
those of the stop; the environments start a new episode, seeded ``seed + episodes done`` so that the resumed part
draws new layouts instead of repeating the first ones: a resumed run is a valid run of the same length, not the
uninterrupted one to the digit.

Layout, next to the agent's zip ``<dir>/<stem>.zip``::

    <dir>/<stem>_checkpoint/latest.json        names the newest complete checkpoint (written last, atomically)
    <dir>/<stem>_checkpoint/ep000150_002/model.zip, replay_buffer.pkl, state.json   (episodes done, save number)

A checkpoint folder is complete before ``latest.json`` names it, so a stop while one is written leaves the
previous one in use; older folders are removed once the new one is named. The agent and its buffer are unpickled
when resumed, so they are code: state.json records their SHA-256 and a file that differs is refused before it is
loaded (a checkpoint written before the hashes were recorded loads with a logged note that it runs as trusted code).
"""
from __future__ import annotations

import json
import logging
import os
import shutil
from pathlib import Path
from typing import Any, Dict, List, Optional, Union

from drone_ml_main.atomic_io import atomic_save, atomic_write_json
from drone_ml_main.rl.policies import file_sha256


PathLike = Union[str, os.PathLike]

CHECKPOINT_FORMAT = "drone_ml_main.rl_checkpoint/1"
LATEST = "latest.json"
PICKLED = ("model.zip", "replay_buffer.pkl")
"""The checkpoint files that are unpickled on resume, whose SHA-256 state.json records."""

_log = logging.getLogger(__name__)


class CheckpointError(ValueError):
    """A checkpoint that is missing, damaged or from another run's settings; the message names the folder."""


class TrainingCheckpoint:
    """The checkpoints of the agent trained into ``model_path`` (see the module doc).

    :param model_path: the agent's zip, e.g. config/agents/dqn_thesis_ros.zip.
    """

    def __init__(self, model_path: PathLike) -> None:
        path = Path(model_path)
        self.folder = path.with_name(f"{path.stem}_checkpoint")

    def save(self, model: Any, state: Dict[str, Any]) -> Path:
        """Write ``model`` (and its replay buffer, when it has one) and ``state`` as the newest checkpoint; its
        folder. ``state`` must hold ``episodes_done``; it is stored with the format tag."""
        # a folder of its own, even for the same episode count (a stop right after a periodic save): the one
        # latest.json names is never written into
        number = self._last_save_number() + 1
        folder = self.folder / f"ep{int(state['episodes_done']):06d}_{number:03d}"
        shutil.rmtree(folder, ignore_errors=True)  # a save cut short under this very name (never the named one)
        atomic_save(model.save, folder / "model.zip")
        if hasattr(model, "save_replay_buffer") and getattr(model, "replay_buffer", None) is not None:
            atomic_save(model.save_replay_buffer, folder / "replay_buffer.pkl")
        hashes = {name: file_sha256(folder / name) for name in PICKLED if (folder / name).is_file()}
        atomic_write_json(folder / "state.json", dict(state, format=CHECKPOINT_FORMAT, sha256=hashes))
        atomic_write_json(self.folder / LATEST, {"checkpoint": folder.name, "save": number})
        for old in self.folder.glob("ep*"):
            if old.is_dir() and old.name != folder.name:
                shutil.rmtree(old, ignore_errors=True)
        return folder

    def _last_save_number(self) -> int:
        try:
            return int(json.loads((self.folder / LATEST).read_text())["save"])
        except (OSError, ValueError, KeyError, TypeError):
            return 0

    def exists(self) -> bool:
        """Whether a checkpoint (complete or not) is there."""
        return (self.folder / LATEST).exists() or any(self.folder.glob("ep*"))

    def latest(self) -> Path:
        """The newest complete checkpoint's folder; CheckpointError when there is none or it is damaged."""
        pointer = self.folder / LATEST
        try:
            name = json.loads(pointer.read_text())["checkpoint"]
        except FileNotFoundError:
            raise CheckpointError(f"no checkpoint to resume from in {self.folder} (a run writes one every "
                                  f"--checkpoint-every episodes and when it is stopped)") from None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise CheckpointError(f"{pointer}: unreadable checkpoint pointer ({exc})") from None
        folder = self.folder / str(name)
        if not (folder / "model.zip").is_file() or not (folder / "state.json").is_file():
            raise CheckpointError(f"{folder}: incomplete checkpoint (model.zip or state.json missing)")
        return folder

    def load_state(self) -> Dict[str, Any]:
        """The newest checkpoint's state (see :meth:`save`); CheckpointError when it cannot be used."""
        path = self.latest() / "state.json"
        try:
            state = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise CheckpointError(f"{path}: unreadable checkpoint state ({exc})") from None
        if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
            raise CheckpointError(f"{path} is not a drone_ml_main training checkpoint ({CHECKPOINT_FORMAT})")
        return state

    def verify(self, state: Dict[str, Any]) -> None:
        """CheckpointError naming the file when a pickled file of the newest checkpoint differs from the SHA-256
        its ``state`` (:meth:`load_state`) recorded; a logged note for a checkpoint that recorded none."""
        folder = self.latest()
        recorded = state.get("sha256")
        if not isinstance(recorded, dict):
            _log.warning("checkpoint %s records no SHA-256 (written by an older version): its agent and buffer are "
                         "unpickled, i.e. run as code; resume only checkpoints you trust", folder)
            return
        for name in PICKLED:
            if (folder / name).is_file() and file_sha256(folder / name) != recorded.get(name):
                raise CheckpointError(f"{folder / name} differs from the SHA-256 its state.json recorded "
                                      f"({recorded.get(name) or 'none'}): refused, it would be unpickled")

    def load_model(self, algorithm: Any, env: Any, **kwargs: Any) -> Any:
        """``algorithm.load`` of the newest checkpoint's agent on ``env``, with its replay buffer when saved, after
        :meth:`verify` (CheckpointError for a file that differs from its recorded SHA-256)."""
        self.verify(self.load_state())
        folder = self.latest()
        model = algorithm.load(str(folder / "model.zip"), env=env, device="cpu", **kwargs)
        if (folder / "replay_buffer.pkl").is_file():
            model.load_replay_buffer(str(folder / "replay_buffer.pkl"))
        return model

    def remove(self) -> None:
        """Delete every checkpoint of this agent (after the finished agent is saved)."""
        shutil.rmtree(self.folder, ignore_errors=True)


def check_settings(saved: Dict[str, Any], now: Dict[str, Any], folder: Path) -> None:
    """CheckpointError naming each setting in which the resumed run differs from the checkpointed one."""
    differ: List[str] = [f"{key} {saved.get(key)!r} (now {value!r})" for key, value in now.items()
                         if saved.get(key) != value]
    if differ:
        raise CheckpointError(f"{folder} was written by a run with other settings: {', '.join(differ)}; resume "
                              f"with the same ones, or start anew without --resume")


def episodes_done(state: Optional[Dict[str, Any]]) -> int:
    """Finished episodes of a checkpoint state (0 for None: a fresh run)."""
    return 0 if state is None else int(state["episodes_done"])
