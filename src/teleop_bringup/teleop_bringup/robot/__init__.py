"""teleop-robot: the project's 1-DOF robot behind the ros2_control contract."""
