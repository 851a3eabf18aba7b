"""Load generator for the recorder benchmark (a separate process): publishes this system's
messages on its six topics, with its QoS, at a given rate for a given time.

The mix is the real-time mode's: per step one master sample, one delivery to the slave, one
slave sample and one delivery to the master (one row each), and every 50 steps one
telemetry batch of 50 rows per side, with step indices, times and sample stamps as a run
has them (the recorder's view, when on, is made of them). Prints one JSON line: what was
published.

``python bench/recorder_load.py RATE SECONDS [RECORDERS]``: RATE messages per second.
"""
from __future__ import annotations

import json
import struct
import sys
import time


def messages(n_steps: int):
    """Per step the serialized (topic, message) pairs, and per telemetry batch, as the nodes
    publish them (rclpy publishes bytes without converting anything): step k's rows carry
    k and t = k ms. Encoded before the timed loop; the samples' stamp (their last 8 bytes)
    is set when they are published (stamped())."""
    import numpy as np
    from teleop_channel import topics
    from teleop_control import registry
    from teleop_plants import layouts
    from teleop_channel.wire import wire_encode as enc
    m_lay, s_lay = layouts.MASTER_SAMPLE, layouts.SLAVE_SAMPLE
    paper = registry.get("smc").layouts     # the paper's telemetry layouts
    steps = []
    for k in range(n_steps):
        t, stamp = k * 1e-3, 0.0
        ms = [k, t, 0.1, 0.2, 0.3, 0.4, stamp]
        ss = [k, t, 0.1, 0.2, 0.3, stamp]
        steps.append([(topics.MASTER_TO_CHANNEL, enc(m_lay, ms, 1)),
                      (topics.CHANNEL_TO_SLAVE, enc(layouts.MASTER_DELIVERY, [-1, 1] + ms, 1)),
                      (topics.SLAVE_TO_CHANNEL, enc(s_lay, ss, 1)),
                      (topics.CHANNEL_TO_MASTER, enc(layouts.SLAVE_DELIVERY, [-1, 1] + ss, 1))])
    tel = []
    for k0 in range(0, n_steps - 49, 50):
        batch = []
        for lay, topic in ((paper.master_telemetry, topics.MASTER_TELEMETRY),
                           (paper.slave_telemetry, topics.SLAVE_TELEMETRY)):
            rows = np.full((50, lay.width), 0.5)
            rows[:, 0] = np.arange(k0, k0 + 50)
            rows[:, 1] = rows[:, 0] * 1e-3
            batch.append((topic, enc(lay, rows.reshape(-1), 50)))
        tel.append(batch)
    return steps, tel


STAMPED = None     # the topics whose messages end with the sender's wall clock (stamp)


def stamped(topic: str, msg: bytes) -> bytes:
    """``msg`` with its stamp set to now, as a real-time node sets it, on the sample topics."""
    if topic in STAMPED:
        return msg[:-8] + struct.pack("<d", time.time())
    return msg


def main(argv) -> int:
    rate, seconds = float(argv[0]), float(argv[1])
    recorders = int(argv[2]) if len(argv) > 2 else 1
    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray
    from teleop_channel import topics
    rclpy.init()
    node = Node("bench_recorder_load")
    qos = topics.teleop_qos()
    pubs = {t: node.create_publisher(Float64MultiArray, t, qos) for t in topics.ALL_TOPICS}
    # A schedule of whole steps: 4 messages per step, + 2 telemetry every 50 steps.
    per_step = 4 + 2 / 50
    step_period = per_step / rate
    n_steps = int(seconds / step_period)
    global STAMPED
    STAMPED = {topics.MASTER_TO_CHANNEL, topics.SLAVE_TO_CHANNEL}
    steps, tels = messages(n_steps)
    sizes = {t: len(m) for t, m in steps[0] + tels[0]}
    deadline = time.monotonic() + 30.0
    while any(p.get_subscription_count() < recorders for p in pubs.values()):
        if time.monotonic() > deadline:
            print(json.dumps({"error": "the recorder never subscribed"}), flush=True)
            return 1
        time.sleep(0.01)
    time.sleep(0.5)   # let the recorder's readers match our writers too (volatile QoS)
    sent = {t: 0 for t in pubs}
    t0 = time.monotonic()
    for k in range(n_steps):
        due = t0 + k * step_period
        now = time.monotonic()
        if due > now:
            time.sleep(due - now)
        for t, m in steps[k]:
            pubs[t].publish(stamped(t, m))
            sent[t] += 1
        if k % 50 == 49:
            for t, m in tels[k // 50]:
                pubs[t].publish(m)
                sent[t] += 1
    wall = time.monotonic() - t0
    ok = all(p.wait_for_all_acked(rclpy.duration.Duration(seconds=20.0)) for p in pubs.values())
    total = sum(sent.values())
    print(json.dumps({"sent": sent, "total": total, "wall_s": wall,
                      "offered_per_s": total / wall, "acked": ok,
                      "bytes": sizes}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
