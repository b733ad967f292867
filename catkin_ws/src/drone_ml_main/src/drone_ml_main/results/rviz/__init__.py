"""rviz with config/mission.rviz, on the user's display or headless on Xvfb: one module per idea.

- :mod:`.window`: the window and its layout (mission.rviz's path and size, its QMainWindow State, where the image
  panels and the 3D view lie in a screenshot);
- :mod:`.display`: X displays (a private Xvfb, screenshots of a display);
- :mod:`.images`: checks on a screenshot (content, the camera panels, the scene, the TF frames and the Iris);
- :mod:`.supervisor`: rviz and the mission_markers node as processes (:class:`~.supervisor.RvizCapture`);
- :mod:`.replay`: a bag played (``rosbag play --clock``, use_sim_time) into that rviz;
- :mod:`.cli`: the command line (``python -m drone_ml_main.results.rviz_capture``, which re-exports all of them).
"""
