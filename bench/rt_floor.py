"""The machine's floor for a 1 kHz loop: a lone SCHED_FIFO thread that sleeps to absolute
deadlines and does nothing else (no ROS, no other thread), with the settings of the
system's stepping loop (the same priority, timer slack and sleep, scheduling).

``python bench/rt_floor.py SECONDS OUT.npy``: saves each period's lateness (s: start time
minus deadline) for SECONDS; the benchmark turns them into periods exactly as it does the
loop's telemetry (period k = dt + lateness[k] - lateness[k-1]).
"""
from __future__ import annotations

import gc
import sys
import time

DT = 0.001


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: rt_floor.py SECONDS OUT.npy", file=sys.stderr)
        return 2
    seconds, out = float(argv[0]), argv[1]
    import numpy as np
    from teleop_channel.scheduling import LOOP_PRIORITY, realtime_thread, sleep_until
    how = realtime_thread(LOOP_PRIORITY)
    n = int(round(seconds / DT))
    late = np.zeros(n)
    gc.freeze()
    t0 = time.monotonic() + 0.05
    for k in range(n):
        deadline = t0 + k * DT
        sleep_until(deadline)
        late[k] = time.monotonic() - deadline
    np.save(out, late)
    print(how, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
