"""A run's figures, one module per robot kind (one_dof, arm)."""
