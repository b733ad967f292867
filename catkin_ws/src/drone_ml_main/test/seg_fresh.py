"""The fresh frames of unseen scenes the segmentation tests share (conftest.py's ``fresh`` fixture renders them):
the test-split scene seeds of data-set seed FRESH_SEED, none of them a training or validation scene of the shipped
data set (seed 0), nor of the default test split."""
FRESH_SEED = 1
FRESH_FRAMES = 12
