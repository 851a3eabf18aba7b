"""What the per-sample view costs a run: the 50 s lock-step ``teleop-launch`` end to end
with the view off (``--no-view``), on (the default), and on with the live Foxglove server
(``--foxglove``, no client connected), interleaved so that each sees the same machine load.

Each figure is the median of ``repeats`` runs (wall time of the whole teleop-launch, its
stepping span from the recorder's receive times, the CPU time of all its processes, the
bag's size); ``*_minus_view_off_s`` are medians of the differences to the view-off run of
the same round. The recorder's own cost (lossless message rate with the view on)
is bench_recorder's ``view_on`` variant.
"""
from __future__ import annotations

import socket

from _common import median
from bench_lockstep import DURATION, one_run, reference_trajectory, summarise


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


VARIANTS = {   # name -> teleop-launch options (a port is chosen per run)
    "view_off": ("--no-view",),
    "view_on": (),
    "view_on_foxglove": ("--foxglove", "PORT"),
}


def run(repeats: int = 3, duration: float = DURATION, variants=VARIANTS) -> dict:
    reference = reference_trajectory(duration)
    runs = {name: [] for name in variants}
    for _ in range(repeats):
        for name, args in variants.items():
            args = tuple(f"127.0.0.1:{free_port()}" if a == "PORT" else a for a in args)
            runs[name].append(one_run(duration, reference=reference, args=args))
    out = {name: dict(summarise(r), walls_s=[x["wall_s"] for x in r])
           for name, r in runs.items()}
    off = out["view_off"]["wall_s"]
    for name, r in out.items():
        r["wall_vs_view_off"] = r["wall_s"] / off if off else None
        for key in ("wall_s", "cpu_s"):      # paired with the view-off run of the same round
            r[f"{key[:-2]}_minus_view_off_s"] = median([
                a[key] - b[key] for a, b in zip(runs[name], runs["view_off"])])
    return out


if __name__ == "__main__":
    import argparse
    import json
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--duration", type=float, default=DURATION)
    a = p.parse_args()
    print(json.dumps(run(a.repeats, a.duration), indent=1))
