"""Bring-up: the scenario configuration, the reference simulator, the launcher, the recorder."""
