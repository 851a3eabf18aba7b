"""One row of the fault matrix (docs/faults.md), as the fault runs return it."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class FaultRow:
    """One row of the fault matrix; ``evidence`` holds the numbers the test asserts on."""

    fault: str            # what was injected
    behaviour: str        # what the system did
    lost: str             # messages or samples lost, as counted
    recovered: str        # whether (and how) it recovered
    test: str             # the test that asserts this row
    evidence: dict = field(default_factory=dict)
