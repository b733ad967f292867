"""Perception (thesis 4.1, 4.2.1, 5.1.1): from a U-Net mask to target centroids (mask_analysis) and from
centroids and the organised point cloud to positions in the local frame (projection).
"""
