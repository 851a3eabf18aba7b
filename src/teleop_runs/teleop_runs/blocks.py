"""Column pieces of any length in, fixed-size blocks out: the streamed metrics' buffer.

The metrics accumulators (:mod:`teleop_runs.metrics.one_dof`, :mod:`teleop_runs.metrics.arm`)
take their sums block by block so that memory does not grow with the run; the bag reader
hands them pieces of whatever length its chunks have. A :class:`BlockQueue` holds the
pieces not yet taken (at most one block's worth plus the last piece).
"""
from __future__ import annotations

import numpy as np


class BlockQueue:
    """Pieces ({column: array}, equal lengths, a ``t`` column) queued; blocks taken out."""

    def __init__(self) -> None:
        self.pieces: list[dict[str, np.ndarray]] = []
        self.n = 0          # rows queued

    def put(self, piece: dict[str, np.ndarray], n: int) -> None:
        """Queue ``piece`` of ``n`` rows."""
        self.pieces.append(piece)
        self.n += n

    def take(self, n: int) -> dict[str, np.ndarray]:
        """The first ``n`` queued rows as one piece (the rest stays queued)."""
        joined = {c: np.concatenate([p[c] for p in self.pieces]) for c in self.pieces[0]}
        rest = {c: v[n:] for c, v in joined.items()}
        self.pieces = [rest] if len(rest["t"]) else []
        self.n = len(rest["t"])
        return {c: v[:n] for c, v in joined.items()}
