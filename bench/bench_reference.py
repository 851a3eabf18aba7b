"""Reference simulator: steps per second on the 50 s paper scenario (one process, no ROS).

Both stations, both delay lines and both inboxes stepped in one loop (teleop_runs.sim),
exactly the code the distributed nodes run; the baseline for the distributed figures.
"""
from __future__ import annotations

import time

from _common import median, steal_meter

DURATION = 50.0


def run(repeats: int = 5, duration: float = DURATION) -> dict:
    from teleop_runs.sim import run_reference
    from teleop_scenario.config import load_scenario
    sc = load_scenario(duration=duration)
    run_reference(sc, steps=2000)                         # warm-up (imports, caches)
    walls = []
    with steal_meter() as steal:
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = run_reference(sc)
            walls.append(time.perf_counter() - t0)
        assert len(res.trajectory) == sc.steps and not res.diverged
    wall = median(walls)
    return {"steps": sc.steps, "wall_s": wall, "steps_per_s": sc.steps / wall,
            "realtime_factor": duration / wall, "repeats": repeats,
            "walls_s": walls, "steal_share": steal["steal_share"]}


if __name__ == "__main__":
    print(run())
