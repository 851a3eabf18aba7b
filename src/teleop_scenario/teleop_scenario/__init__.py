"""The scenario: config/paper.yaml loaded into typed, validated objects (no ROS)."""
