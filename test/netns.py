"""Two test hosts on one machine: two network namespaces joined by a veth pair (Linux, root).

Used by test/test_two_hosts.py to put the master on one "host" and the slave, the channel and
the recorder on the other, so that their traffic really crosses a link (docs/two_hosts.md).
Everything lives inside the two namespaces the caller creates: a private /30 (10.231.0.1 and
10.231.0.2 by default) exists only there, each namespace has only its loopback and its end
of the veth, and IPv6 is switched off inside them (no link-local chatter on the link). The
namespaces, and with them the veth pair, are removed by :meth:`TwoHosts.destroy`; names
carry the creating process' pid, and :func:`remove_stale` removes those of dead processes
(a crashed earlier run).

``ip netns exec NS CMD`` execs CMD, so a process started through :meth:`TwoHosts.argv` has
the pid that Popen reports and can be signalled directly.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
from dataclasses import dataclass, field

PREFIX = "t2h"
_NAME = re.compile(rf"^{PREFIX}-(\d+)-[a-z]+$")
SIDES = ("a", "b")


def _ip(*args: str, check: bool = True, timeout: float = 10.0) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check,
                          timeout=timeout)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def namespaces() -> list[str]:
    out = _ip("netns", "list", check=False).stdout
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def remove_stale() -> list[str]:
    """Delete our namespaces whose creating process is gone; the names deleted."""
    gone = []
    for name in namespaces():
        m = _NAME.match(name)
        if m and (int(m.group(1)) == os.getpid() or not _pid_alive(int(m.group(1)))):
            if _ip("netns", "del", name, check=False).returncode == 0:
                gone.append(name)
    return gone


def probe() -> str | None:
    """None if namespaces and a veth pair can be made here, else the reason they cannot."""
    if shutil.which("ip") is None:
        return "the `ip` tool (iproute2) is not installed"
    name = f"{PREFIX}-{os.getpid()}-probe"
    _ip("netns", "del", name, check=False)
    try:
        r = _ip("netns", "add", name, check=False)
        if r.returncode != 0:
            return f"`ip netns add` failed: {r.stderr.strip() or r.returncode}"
        r = _ip("-n", name, "link", "add", "t2hprobe0", "type", "veth", "peer", "name",
                "t2hprobe1", check=False)
        if r.returncode != 0:
            return f"cannot create a veth pair: {r.stderr.strip() or r.returncode}"
        r = _ip("netns", "exec", name, "true", check=False)
        if r.returncode != 0:
            return f"`ip netns exec` failed: {r.stderr.strip() or r.returncode}"
        return None
    except (OSError, subprocess.SubprocessError) as err:
        return f"cannot run ip: {err}"
    finally:
        _ip("netns", "del", name, check=False)


@dataclass
class TwoHosts:
    """Namespaces ``ns["a"]`` and ``ns["b"]`` with veth ends ``veth[...]`` and addresses
    ``addr[...]`` (a /30 each). ``with TwoHosts() as hosts: ...`` creates and removes them."""

    tag: str = ""
    addresses: tuple[str, str] = ("10.231.0.1", "10.231.0.2")
    prefix_len: int = 30
    ns: dict = field(init=False)
    veth: dict = field(init=False)
    addr: dict = field(init=False)
    ipv6_off: bool = field(init=False, default=False)

    def __post_init__(self):
        tag = self.tag or str(os.getpid())
        self.ns = {s: f"{PREFIX}-{tag}-{s}" for s in SIDES}
        self.veth = {s: f"{PREFIX}{tag}{s}"[:15] for s in SIDES}
        self.addr = dict(zip(SIDES, self.addresses))

    def peer(self, side: str) -> str:
        """The other host's address, as seen from ``side``."""
        return self.addr["b" if side == "a" else "a"]

    def create(self) -> TwoHosts:
        remove_stale()
        for s in SIDES:
            _ip("netns", "del", self.ns[s], check=False)
        try:
            for s in SIDES:
                _ip("netns", "add", self.ns[s])
            _ip("link", "add", self.veth["a"], "netns", self.ns["a"], "type", "veth",
                "peer", "name", self.veth["b"], "netns", self.ns["b"])
            off = True
            for s in SIDES:
                ns = self.ns[s]
                r = subprocess.run(["ip", "netns", "exec", ns, "sysctl", "-q", "-w",
                                    "net.ipv6.conf.all.disable_ipv6=1",
                                    "net.ipv6.conf.default.disable_ipv6=1"],
                                   capture_output=True, text=True, timeout=10)
                off = off and r.returncode == 0
                _ip("-n", ns, "addr", "add", f"{self.addr[s]}/{self.prefix_len}", "dev",
                    self.veth[s])
                _ip("-n", ns, "link", "set", "lo", "up")
                _ip("-n", ns, "link", "set", self.veth[s], "up")
            self.ipv6_off = off
        except BaseException:
            self.destroy()
            raise
        return self

    def destroy(self) -> None:
        for s in SIDES:
            _ip("netns", "del", self.ns[s], check=False)

    def argv(self, side: str, command: list[str]) -> list[str]:
        return ["ip", "netns", "exec", self.ns[side], *command]

    def counters(self, side: str) -> dict[str, int]:
        """The veth end's statistics (bytes, packets, multicast received), read from
        /sys/class/net/<veth>/statistics inside the namespace."""
        names = ("tx_bytes", "rx_bytes", "tx_packets", "rx_packets", "multicast")
        base = f"/sys/class/net/{self.veth[side]}/statistics"
        r = subprocess.run(["ip", "netns", "exec", self.ns[side], "cat",
                            *(f"{base}/{n}" for n in names)],
                           capture_output=True, text=True, check=True, timeout=10)
        return dict(zip(names, (int(x) for x in r.stdout.split())))

    def __enter__(self) -> TwoHosts:
        return self.create()

    def __exit__(self, *exc) -> None:
        self.destroy()


def ros_environment(base: dict[str, str], peer: str, domain_id: int) -> dict[str, str]:
    """A ROS process' environment on one test host: discovery only on its own loopback and
    at the peer's address (ROS_STATIC_PEERS, which Jazzy's rmw_fastrtps adds as an initial
    peer also under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, multicast discovery off), Fast
    DDS on UDPv4 only (no shared memory that could bypass the link), its own domain."""
    drop = {"ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS", "ROS_AUTOMATIC_DISCOVERY_RANGE",
            "ROS_DOMAIN_ID", "ROS_DISCOVERY_SERVER", "ROS_SUPER_CLIENT", "RMW_IMPLEMENTATION"}
    env = {k: v for k, v in base.items()
           if k not in drop and not k.startswith(("FASTRTPS_", "FASTDDS_", "RMW_FASTRTPS_"))}
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_STATIC_PEERS=peer,
               ROS_DOMAIN_ID=str(domain_id), FASTDDS_BUILTIN_TRANSPORTS="UDPv4",
               RMW_IMPLEMENTATION="rmw_fastrtps_cpp", PYTHONUNBUFFERED="1")
    return env
