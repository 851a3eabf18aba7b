"""A run as data, ROS-free: the reference simulator, runs read back from bags,
trajectories, divergence, metrics and plots.
"""
