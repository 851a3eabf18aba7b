"""A run's metrics, one module per robot kind (one_dof, arm)."""
