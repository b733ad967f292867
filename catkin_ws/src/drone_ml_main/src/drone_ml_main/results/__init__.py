"""Results of a mission (thesis chapter 6): the one target matcher, the summary, plots and the rviz view.
"""
