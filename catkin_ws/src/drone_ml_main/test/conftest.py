"""Fixtures the tests share: torch on one thread (the nodes' setting), fresh frames of unseen scenes (segmentation),
and a parameter server behind rospy's calls (params, thesis_mode).

The frames come from the test-split scene seeds of data-set seed 1 (segmentation.dataset.scene_seed): no training or
validation scene of the shipped data set (seed 0) is among them, nor the default test split. Rendered once per run.
"""
from typing import Any, Callable, Dict, Iterator, List, Tuple

import numpy as np
import pytest
from seg_fresh import FRESH_FRAMES, FRESH_SEED


@pytest.fixture(scope="module")
def one_torch_thread() -> Iterator[None]:
    """torch on one thread for the module's tests, as the control node runs it (~threads 1)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> Tuple[List[np.ndarray], List[np.ndarray], dict]:
    """(images, masks, manifest) of FRESH_FRAMES frames of unseen scenes (seed FRESH_SEED's test split)."""
    from drone_ml_main.segmentation.dataset import generate_split
    from drone_ml_main.segmentation.evaluate import load_split

    split_dir = tmp_path_factory.mktemp("fresh") / "test"
    manifest = generate_split(split_dir, "test", FRESH_FRAMES, seed=FRESH_SEED)
    images, masks = load_split(split_dir)
    return images, masks, manifest


@pytest.fixture
def param_server(monkeypatch: pytest.MonkeyPatch) -> Callable[[str], Tuple[Dict[str, Any], List[str]]]:
    """A factory: ``param_server(ns)`` puts a parameter server behind rospy's calls for a node in namespace ``ns``
    ("/" the root, "/m1/"): a dict of names as the node writes them (~x, mission/x, x), and the list of the warnings
    logged (their texts); params' record of deprecated names read is emptied."""
    def make(ns: str) -> Tuple[Dict[str, Any], List[str]]:
        import rospy

        from drone_ml_main import params

        values: Dict[str, Any] = {}
        warnings: List[str] = []
        monkeypatch.setattr(rospy.core, "is_initialized", lambda: True)
        monkeypatch.setattr(rospy, "has_param", lambda key: key in values)
        monkeypatch.setattr(rospy, "get_param", lambda key, *default: values[key])
        monkeypatch.setattr(rospy, "resolve_name", lambda key: ns + key)
        monkeypatch.setattr(rospy, "logwarn", lambda text, *args: warnings.append(text % args))
        monkeypatch.setattr(params, "_DEPRECATED_READS", set())
        return values, warnings
    return make
