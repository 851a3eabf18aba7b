"""Reading a recorded run back from its MCAP bag (telemetry as arrays, streamed)."""
