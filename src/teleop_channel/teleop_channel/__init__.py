"""The communication channel: message layouts, the delay line and the relay node."""
