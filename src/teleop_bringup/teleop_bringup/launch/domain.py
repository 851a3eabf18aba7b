"""Which ROS domain a run uses: a free one per run on this machine, found with lock files.

Each domain id d of 1..100 has a lock file ``<tmp>/teleop-ros-domains/<d>.lock``; a run that
uses domain d holds an exclusive ``flock`` on it for as long as it runs (the kernel drops it
when the process ends, however it ends: no stale locks). Without ``ROS_DOMAIN_ID`` the
launcher takes the first free id, starting from one derived from its pid (so that programs
that do not take these locks spread out as before), and two launchers on one machine never
share a domain. With ``ROS_DOMAIN_ID`` set by the user the launcher uses it whatever the
locks say, takes its lock if it is free and otherwise reports that another run uses it: the
two runs are then kept apart by their run ids (teleop_channel.codec), not by DDS.

0 and 101 are never chosen (0 is every stray ROS process's default; higher ids put Fast
DDS's ports, 7400 + 250 d + ..., into the ephemeral port range). ``TELEOP_DOMAIN_RANGE=LO-HI``
narrows the ids chosen from (e.g. a range per person on a shared machine).
"""
from __future__ import annotations

import errno
import fcntl
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

DOMAINS = range(1, 101)


def lock_dir() -> Path:
    return Path(tempfile.gettempdir()) / "teleop-ros-domains"


@dataclass
class Domain:
    """The run's domain id; ``fd`` holds its lock (None: another process holds it)."""

    id: int
    chosen: bool            # True: picked here; False: the user's ROS_DOMAIN_ID
    fd: int | None

    @property
    def shared(self) -> bool:
        """Another process on this machine holds this domain's lock."""
        return self.fd is None

    def describe(self) -> str:
        if self.chosen and not self.shared:
            return f"ROS_DOMAIN_ID={self.id} (a free one, chosen for this run)"
        if self.chosen:
            return (f"ROS_DOMAIN_ID={self.id} (no free one in the range: shared with another "
                    f"run on this machine, kept apart by the run ids)")
        if self.shared:
            return (f"ROS_DOMAIN_ID={self.id} (yours; another run on this machine uses it "
                    f"too: the runs are kept apart by their run ids)")
        return f"ROS_DOMAIN_ID={self.id} (yours)"

    def release(self) -> None:
        if self.fd is not None and self.fd >= 0:
            os.close(self.fd)
        self.fd = None


def try_lock(domain: int, directory: Path | None = None) -> int | None:
    """The fd of ``domain``'s lock file, locked, or None if another process holds it."""
    d = directory if directory is not None else lock_dir()
    try:
        d.mkdir(mode=0o1777, exist_ok=True)
        fd = os.open(d / f"{domain}.lock", os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:          # no usable temp dir: behave as if nobody held it
        return -1
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as err:
        os.close(fd)
        if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
            return None
        return -1
    return fd


def domain_range(text: str) -> range:
    """The ids of ``TELEOP_DOMAIN_RANGE`` (``LO-HI``, inclusive; '' = 1-100)."""
    if not text.strip():
        return DOMAINS
    try:
        lo, hi = (int(x) for x in text.split("-"))
    except ValueError:
        raise ValueError(f"TELEOP_DOMAIN_RANGE={text!r}: expected LO-HI, e.g. 41-49") from None
    if not 1 <= lo <= hi <= 232:
        raise ValueError(f"TELEOP_DOMAIN_RANGE={text!r}: need 1 <= LO <= HI <= 232")
    return range(lo, hi + 1)


def acquire(env: dict[str, str], directory: Path | None = None) -> Domain:
    """The domain of a run started with environment ``env`` (its ROS_DOMAIN_ID if set;
    ValueError if that is not a domain id)."""
    user = env.get("ROS_DOMAIN_ID", "").strip()
    if user:
        try:
            value = int(user)
        except ValueError:
            raise ValueError(f"ROS_DOMAIN_ID={user!r}: not an integer") from None
        if not 0 <= value <= 232:
            raise ValueError(f"ROS_DOMAIN_ID={user!r}: must be in 0..232 (Fast DDS)")
        fd = try_lock(value, directory)
        return Domain(value, False, fd)
    ids = domain_range(env.get("TELEOP_DOMAIN_RANGE", ""))
    start = os.getpid() % len(ids)
    order = list(ids[start:]) + list(ids[:start])
    for d in order:
        fd = try_lock(d, directory)
        if fd is not None:
            return Domain(d, True, fd)
    return Domain(order[0], True, None)      # all 100 taken: share one, say so
