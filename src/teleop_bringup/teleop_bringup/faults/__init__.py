"""The fault matrix: faults injected into the pure parts and the live nodes."""
