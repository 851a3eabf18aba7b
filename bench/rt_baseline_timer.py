"""The real-time baseline: a plain rclpy timer loop at 1 kHz (``create_timer`` on a node,
spun by rclpy's default SingleThreadedExecutor, normal scheduling, nothing tuned).

``python bench/rt_baseline_timer.py SECONDS OUT.npy``: records time.monotonic() at the start
of every callback for SECONDS and saves them.
"""
from __future__ import annotations

import sys
import time


def main(argv) -> int:
    seconds, out = float(argv[0]), argv[1]
    import numpy as np
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    rclpy.init()
    node = Node("bench_rt_baseline")
    stamps = []
    node.create_timer(0.001, lambda: stamps.append(time.monotonic()))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.1)
    np.save(out, np.array(stamps))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
