"""Target segmentation (thesis chapter 3): the U-Net, its data sets (VIA masks, simulator-labelled
scenes), training and evaluation. Only dataset and evaluate need the simulator (uav_sim_bridge), to render scenes.
"""
