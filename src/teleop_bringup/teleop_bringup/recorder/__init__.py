"""The MCAP recorder node and its parts (subscriptions, QoS, drain, parameters)."""
