"""The slave side: impedance and sliding-mode impedance laws, the slave station, its node."""
