"""A Fast DDS 2.14 XML profile that starts Fast DDS's own threads at a real-time priority.

Fast DDS runs its reception threads (one per transport port: shared memory and UDP), its
event thread (the reliable protocol's heartbeats, acknowledgements and resends) and its
flow-controller sender at normal scheduling unless told otherwise. Under load a normal
thread waits milliseconds for a core; these threads carry every sample in and take the
locks that a real-time loop's ``publish`` takes too (the writer's history on the sending
side, the receiving port in shared memory), so a preempted one stalls the loop behind it.
The profile gives them SCHED_FIFO from their creation on (Fast DDS applies the
``ThreadSettings`` itself, in each thread): the participant's ``timed_events_thread``,
``builtin_controllers_sender_thread``, ``builtin_transports_reception_threads`` and
``discovery_server_thread``, and, as explicit transports (the builtin shared-memory and
UDPv4 ones, same defaults), each transport's ``default_reception_threads``.

Their priority (DDS_PRIORITY, above the stepping loops' 20) is a priority ceiling: a
thread that holds a lock a loop may wait for is never preempted by a loop. Their work is
bounded by the message rate (microseconds per message).

teleop-launch writes the profile in real-time mode and points the nodes at it with
FASTRTPS_DEFAULT_PROFILES_FILE (the variable Fast DDS 2.x reads; FASTDDS_DEFAULT_PROFILES_FILE,
Fast DDS 3's name, is set too), unless the user set one. ROS-free.
"""
from __future__ import annotations

from pathlib import Path

SCHED_FIFO = 1                 # Linux's value, as Fast DDS passes it to pthread_setschedparam
DDS_PRIORITY = 25              # every Fast DDS thread (node_tools.LOOP_PRIORITY is 20)
PROFILE_ENV = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
PRIORITY_ENV = "TELEOP_DDS_PRIORITY"   # another priority, or 0: no profile (comparisons)
PARTICIPANT_THREADS = ("builtin_controllers_sender_thread", "timed_events_thread",
                       "discovery_server_thread", "builtin_transports_reception_threads")
TRANSPORTS = (("teleop_shm", "SHM"), ("teleop_udp", "UDPv4"))


def _settings(tag: str, priority: int, indent: str) -> str:
    return (f"{indent}<{tag}><scheduling_policy>{SCHED_FIFO}</scheduling_policy>"
            f"<priority>{int(priority)}</priority></{tag}>")


def profile_xml(priority: int = DDS_PRIORITY) -> str:
    """The profile's text: every Fast DDS thread at SCHED_FIFO ``priority`` (1-99)."""
    if not 1 <= int(priority) <= 99:
        raise ValueError(f"SCHED_FIFO priority {priority}: must be 1-99")
    transports = "\n".join(
        f"      <transport_descriptor>\n"
        f"        <transport_id>{tid}</transport_id>\n"
        f"        <type>{kind}</type>\n"
        f"{_settings('default_reception_threads', priority, '        ')}\n"
        f"      </transport_descriptor>" for tid, kind in TRANSPORTS)
    threads = "\n".join(_settings(t, priority, "        ") for t in PARTICIPANT_THREADS)
    users = "".join(f"<transport_id>{tid}</transport_id>" for tid, _ in TRANSPORTS)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- written by teleop-launch (teleop_channel.dds_profile): Fast DDS threads at SCHED_FIFO -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
{transports}
    </transport_descriptors>
    <participant profile_name="teleop_realtime" is_default_profile="true">
      <rtps>
        <userTransports>{users}</userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
{threads}
      </rtps>
    </participant>
  </profiles>
</dds>
"""


def configured_priority(env) -> int:
    """The priority asked for in ``env`` (PRIORITY_ENV; default DDS_PRIORITY; 0 = no
    profile). A malformed value is refused with a ValueError naming the variable."""
    text = (env.get(PRIORITY_ENV) or "").strip()
    if not text:
        return DDS_PRIORITY
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"{PRIORITY_ENV}={text!r}: must be 0 (off) or 1-99") from None
    if not 0 <= value <= 99:
        raise ValueError(f"{PRIORITY_ENV}={text!r}: must be 0 (off) or 1-99")
    return value


def write_profile(path: str | Path, priority: int = DDS_PRIORITY) -> Path:
    """Write the profile to ``path``; returns the path."""
    path = Path(path)
    path.write_text(profile_xml(priority))
    return path


def profile_environment(env: dict[str, str], path: str | Path) -> dict[str, str]:
    """``env`` with the profile variables pointing at ``path`` (a user's own profile, if
    FASTRTPS_DEFAULT_PROFILES_FILE is set already, is left as it is)."""
    env = dict(env)
    if not env.get(PROFILE_ENV[0]):
        for name in PROFILE_ENV:
            env[name] = str(path)
    return env
