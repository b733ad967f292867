"""Fixtures the segmentation tests share: torch on one thread (the nodes' setting), and fresh frames of unseen scenes.

The frames come from the test-split scene seeds of data-set seed 1 (segmentation.dataset.scene_seed): no training or
validation scene of the shipped data set (seed 0) is among them, nor the default test split. Rendered once per run.
"""
from typing import Iterator, List, Tuple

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
