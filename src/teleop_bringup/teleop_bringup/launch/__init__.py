"""teleop-launch: the nodes and the recorder as processes, and what is read back."""
