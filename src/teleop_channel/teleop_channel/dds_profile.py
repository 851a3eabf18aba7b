"""The Fast DDS 2.14 XML profile teleop-launch gives its nodes.

1. Writers' heartbeat period (both modes). A node ends by waiting until every reliable
   reader acknowledged what it published (run_loop.wait_acked), and a reader
   acknowledges when a heartbeat asks: Fast DDS's default period is 3 s, so a lock-step
   launch waited 0-3 s (1.5 s on average) at its end for nothing. HEARTBEAT_S = 50 ms
   (``<data_writer>`` default profile, ``times/heartbeatPeriod``): a lost sample is also
   repaired within 50 ms instead of 3 s.
2. Real-time mode: thread settings. Fast DDS runs its reception threads (one per transport
   port: shared memory and UDP), its event thread (the reliable protocol's heartbeats,
   acknowledgements and resends) and its flow-controller sender at normal scheduling
   unless told otherwise. Under load a normal thread waits milliseconds for a core; these
   threads carry every sample in and take the locks that a real-time loop's ``publish``
   takes too (the writer's history on the sending side, the receiving port in shared
   memory), so a preempted one stalls the loop behind it. The profile gives them
   SCHED_FIFO from their creation on (Fast DDS applies the ``ThreadSettings`` itself, in
   each thread): the participant's ``timed_events_thread``,
   ``builtin_controllers_sender_thread``, ``builtin_transports_reception_threads`` and
   ``discovery_server_thread``, and, as explicit transports (the builtin shared-memory and
   UDPv4 ones, same defaults), each transport's ``default_reception_threads``.

3. Real-time mode: the recorder's UDP receive buffer. The recorder takes everything of a
   real-time run over UDP (below). When this was measured it read every sample, about
   4,000 messages a second; since the record taps it reads them from record taps
   (teleop_channel.record_tap), and the machine saw about 46,000 UDP datagrams in a 60 s
   run alone, none dropped. With the kernel's default socket buffer
   (``net.core.rmem_default``, 208 KiB here) its sockets overflowed, and each dropped
   datagram was repaired by the writers (a negative acknowledgement, a resend): in 20 s
   real-time runs alone, 381,452 drops against 346,975 datagrams taken (``RcvbufErrors``
   in ``/proc/net/snmp``, median of 3). The recorder's UDPv4 transport
   asks for RECORDER_RX_BUFFER bytes (``receiveBufferSize``), or the kernel's limit
   ``net.core.rmem_max`` where that is lower (:func:`udp_receive_buffer`): 0 drops of
   636,984 in the same interleaved runs. The loops' lateness and the real-time CPU share
   did not change beyond the spread (bench/ab/realtime_recorder_rx_buffer.json): the buffer buys
   a recorder data path without resends, not real-time CPU.

Their priority, DDS_PRIORITY = 15, is below the stepping loops' 20 and above everything
else of the system (the processes' other threads 10, the recorder's writing thread 5):
above the loops, a burst of Fast DDS work starves them. Measured (a recorder stopped for
1 s, then its backlog resent and taken at once): at 25 the loops fell up to 53 ms behind
(385 steps more than 5 ms late in 24,000), at 15 5.2 ms (6 steps), with no profile
(every thread at 10) 16 ms (53 steps); docs/performance.md.

teleop-launch writes the profile into its run folder and points the nodes at it with
FASTRTPS_DEFAULT_PROFILES_FILE (the variable Fast DDS 2.x reads; FASTDDS_DEFAULT_PROFILES_FILE,
Fast DDS 3's name, is set too), unless the user set one; TELEOP_DDS_PROFILE=0 leaves
the nodes without it (comparisons). ROS-free.
"""
from __future__ import annotations

from pathlib import Path

SCHED_FIFO = 1                 # Linux's value, as Fast DDS passes it to pthread_setschedparam
DDS_PRIORITY = 15              # every Fast DDS thread (scheduling.LOOP_PRIORITY is 20)
PROFILE_ENV = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
PRIORITY_ENV = "TELEOP_DDS_PRIORITY"   # another priority, or 0: no thread settings
PROFILE_SWITCH_ENV = "TELEOP_DDS_PROFILE"  # 0: no profile at all (comparisons)
HEARTBEAT_S = 0.05             # reliable writers' heartbeat period (Fast DDS default: 3 s)
PARTICIPANT_THREADS = ("builtin_controllers_sender_thread", "timed_events_thread",
                       "discovery_server_thread", "builtin_transports_reception_threads")
TRANSPORTS = (("teleop_shm", "SHM"), ("teleop_udp", "UDPv4"))
RECORDER_RX_BUFFER = 4 << 20   # the recorder's UDP receive buffer in real time, bytes
RMEM_MAX = "/proc/sys/net/core/rmem_max"


def udp_receive_buffer(wanted: int = RECORDER_RX_BUFFER, limit_path: str = RMEM_MAX) -> int | None:
    """The UDP receive buffer to ask for: ``wanted`` bytes, or the kernel's limit (the
    number in ``limit_path``) where that is lower; None where the limit cannot be read
    (then the profile leaves the system's default)."""
    try:
        limit = int(Path(limit_path).read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None
    return max(1, min(int(wanted), limit))


def _settings(tag: str, priority: int, indent: str) -> str:
    return (f"{indent}<{tag}><scheduling_policy>{SCHED_FIFO}</scheduling_policy>"
            f"<priority>{int(priority)}</priority></{tag}>")


def profile_xml(priority: int | None = DDS_PRIORITY, heartbeat_s: float = HEARTBEAT_S,
                udp_only: bool = False, rx_buffer: int | None = None) -> str:
    """The profile's text: the writers' heartbeat period, and with ``priority`` (1-99)
    every Fast DDS thread at SCHED_FIFO ``priority`` (None: threads as Fast DDS makes
    them); ``udp_only``: UDPv4 as the only transport (the recorder's, in real time);
    ``rx_buffer``: the UDPv4 transport's socket receive buffer, bytes (None: the system's
    default). Explicit transports send without blocking (``non_blocking_send``)."""
    if priority is not None and not 1 <= int(priority) <= 99:
        raise ValueError(f"SCHED_FIFO priority {priority}: must be 1-99")
    if rx_buffer is not None and not int(rx_buffer) > 0:
        raise ValueError(f"UDP receive buffer {rx_buffer!r} bytes: must be > 0")
    if not 0.0 < heartbeat_s < 3600.0:
        raise ValueError(f"heartbeat period {heartbeat_s!r} s: must be > 0")
    sec = int(heartbeat_s)
    nsec = int(round((heartbeat_s - sec) * 1e9))
    writer = (f'    <data_writer profile_name="teleop_writer" is_default_profile="true">\n'
              f"      <times><heartbeatPeriod><sec>{sec}</sec><nanosec>{nsec}</nanosec>"
              f"</heartbeatPeriod></times>\n"
              f"    </data_writer>\n")
    participant = transports = ""
    if priority is not None or udp_only:
        used = [(t, k) for t, k in TRANSPORTS if k == "UDPv4" or not udp_only]
        rx = (_settings("default_reception_threads", priority, "        ") + "\n"
              if priority is not None else "")
        transports = "    <transport_descriptors>\n" + "\n".join(
            f"      <transport_descriptor>\n"
            f"        <transport_id>{tid}</transport_id>\n"
            f"        <type>{kind}</type>\n"
            + ("        <non_blocking_send>true</non_blocking_send>\n"
               "        <maxInitialPeersRange>32</maxInitialPeersRange>\n" if kind == "UDPv4"
               else "")
            + (f"        <receiveBufferSize>{int(rx_buffer)}</receiveBufferSize>\n"
               if kind == "UDPv4" and rx_buffer is not None else "") + rx +
            "      </transport_descriptor>" for tid, kind in used) + (
            "\n    </transport_descriptors>\n")
        threads = ("\n".join(_settings(t, priority, "        ") for t in PARTICIPANT_THREADS)
                   + "\n" if priority is not None else "")
        users = "".join(f"<transport_id>{tid}</transport_id>" for tid, _ in used)
        # rmw_fastrtps adds its own shared-memory and UDP transports under
        # ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: a UDP-only participant therefore also
        # says where its user data goes, a UDP locator on the loopback (port 0: Fast DDS's
        # well-known port), so that no writer reaches it through shared memory
        locators = ("        <defaultUnicastLocatorList><locator><udpv4><address>127.0.0.1"
                    "</address></udpv4></locator></defaultUnicastLocatorList>\n"
                    if udp_only else "")
        participant = (f'    <participant profile_name="teleop_realtime" '
                       f'is_default_profile="true">\n      <rtps>\n{locators}'
                       f"        <userTransports>{users}</userTransports>\n"
                       f"        <useBuiltinTransports>false</useBuiltinTransports>\n"
                       f"{threads}      </rtps>\n    </participant>\n")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            "<!-- written by teleop-launch (teleop_channel.dds_profile) -->\n"
            '<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">\n'
            "  <profiles>\n" + transports + participant + writer + "  </profiles>\n</dds>\n")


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


def profile_wanted(env) -> bool:
    """False if ``env`` switches the profile off (PROFILE_SWITCH_ENV=0)."""
    return (env.get(PROFILE_SWITCH_ENV) or "1").strip().lower() not in ("0", "off", "no",
                                                                        "false")


def write_profile(path: str | Path, priority: int | None = DDS_PRIORITY,
                  heartbeat_s: float = HEARTBEAT_S, udp_only: bool = False,
                  rx_buffer: int | None = None) -> Path:
    """Write the profile to ``path``; returns the path."""
    path = Path(path)
    path.write_text(profile_xml(priority, heartbeat_s, udp_only, rx_buffer))
    return path


def profile_environment(env: dict[str, str], path: str | Path) -> dict[str, str]:
    """``env`` with the profile variables pointing at ``path`` (a user's own profile, if
    FASTRTPS_DEFAULT_PROFILES_FILE is set already, is left as it is)."""
    env = dict(env)
    if not env.get(PROFILE_ENV[0]):
        for name in PROFILE_ENV:
            env[name] = str(path)
    return env
