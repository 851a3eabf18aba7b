"""ROS-free models of the 1-DOF teleoperation plants and their surroundings.

Nothing in this package imports rclpy: the nodes of ``teleop_master`` and
``teleop_slave`` wrap these models, and the reference simulator of
``teleop_bringup`` calls the very same functions.
"""
