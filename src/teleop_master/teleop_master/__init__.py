"""The master side: impedance and sliding-mode impedance laws, the master station, its node."""
