"""Shared pieces of the benchmarks: machine facts, medians, the ROS environment, children."""
from __future__ import annotations

import contextlib
import os
import platform
import statistics
import subprocess
import sys
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable


def machine() -> dict:
    def version(dist):
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return None
    return {
        "cores": os.cpu_count(),
        "cpu": _cpu_model(),
        "kernel": platform.release(),
        "python": platform.python_version(),
        "rclpy": version("ros-rclpy") or version("ros-jazzy-rclpy"),
        "fast_dds": version("ros-fastrtps"),
        "rmw_fastrtps_cpp": version("ros-rmw-fastrtps-cpp"),
        "load_avg_at_start": [round(x, 2) for x in os.getloadavg()],
    }


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def ros_env(extra: dict | None = None, tree: Path | None = None) -> dict:
    """The children's environment: loopback discovery, a domain of their own.

    ``tree``: run the packages of another source tree (e.g. an older checkout, for a
    baseline measured in the same run) instead of this one."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    env["PYTHONUNBUFFERED"] = "1"
    if tree is not None:
        paths = [str(p) for p in sorted((Path(tree) / "src").glob("*")) if p.is_dir()]
        env["PYTHONPATH"] = os.pathsep.join(paths + [env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env.update(extra or {})
    return env


def run(cmd, env, timeout):
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)


# The first fields of /proc/stat's "cpu" line (jiffies); guest and guest_nice, after them,
# are already counted in user and nice.
CPU_TIME_FIELDS = ("user", "nice", "system", "idle", "iowait", "irq", "softirq", "steal")


def cpu_times(stat: Path = Path("/proc/stat")) -> dict[str, int] | None:
    """The machine's CPU time counters (jiffies) by name, from the first line of /proc/stat
    (None where there is no /proc or the line is short)."""
    try:
        values = [int(x) for x in stat.read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):
        return None
    if len(values) < len(CPU_TIME_FIELDS):
        return None
    return dict(zip(CPU_TIME_FIELDS, values))


@contextlib.contextmanager
def steal_meter(stat: Path = Path("/proc/stat")):
    """Measure the share of the machine's CPU time the hypervisor gave to others while the
    block ran (steal / all, from /proc/stat; 0 on bare metal): ``with steal_meter() as m:``,
    then ``m["steal_share"]`` (None without /proc). A virtual CPU that is stolen runs
    nothing of ours, whatever its priority: a floor no setting in the guest can lower."""
    out: dict = {"steal_share": None}
    before = cpu_times(stat)
    try:
        yield out
    finally:
        after = cpu_times(stat)
        if before and after:
            total = sum(after[f] - before[f] for f in CPU_TIME_FIELDS)
            if total > 0:
                out["steal_share"] = (after["steal"] - before["steal"]) / total


def udp_counters(snmp: Path = Path("/proc/net/snmp")) -> dict[str, int] | None:
    """The kernel's UDP counters by name (``InDatagrams``, ``RcvbufErrors``, ...), from the
    ``Udp:`` header and value lines of ``snmp``; None without them."""
    try:
        lines = [ln.split() for ln in snmp.read_text().splitlines() if ln.startswith("Udp:")]
    except OSError:
        return None
    if len(lines) < 2:
        return None
    return {k: int(v) for k, v in zip(lines[0][1:], lines[1][1:])}


@contextlib.contextmanager
def udp_meter(snmp: Path = Path("/proc/net/snmp")):
    """Datagrams received and dropped for a full socket receive buffer on the machine while
    the block ran: ``m["udp_in"]``, ``m["udp_rcvbuf_errors"]`` (None without /proc). The
    real-time recorder takes every message over UDP: a drop is repaired by a resend."""
    out: dict = {"udp_in": None, "udp_rcvbuf_errors": None}
    before = udp_counters(snmp)
    try:
        yield out
    finally:
        after = udp_counters(snmp)
        if before and after:
            out["udp_in"] = after["InDatagrams"] - before["InDatagrams"]
            out["udp_rcvbuf_errors"] = after["RcvbufErrors"] - before["RcvbufErrors"]
