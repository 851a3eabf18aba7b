"""Both robots external through teleop-robot against the same scenario internal, interleaved.

Each repeat runs ``teleop-launch --mode realtime`` twice on the same scenario (the paper's
1-DOF case, the path shortened so that the slave meets the wall within the run), once with
the plants inside the stations (``internal``) and once with ``--robots external`` (each
plant in a teleop-robot process behind JointState and effort commands), the order
alternating. Per run, from its bag and the nodes' summaries:

* ``lateness_p99_ms``: loop jitter, the p99 of the stations' step lateness (telemetry
  ``lateness``, both sides' steps pooled);
* ``lost``: messages published but not recorded, over every counted topic (the robots'
  states and commands included);
* external only, per side: ``state_to_command_ms`` p50/p99 = the arrival of step k's
  command at the robot (its DDS reception time, teleop-robot ``arrivals_kept``) minus the
  header stamp of the JointState the station used at step k (found by its position, which
  the telemetry records bit for bit; positions seen in more than one state are skipped),
  and ``state_to_send_ms`` (to the command's publication, the record tap's stamp);
  ``extra_delay_ms`` = state_to_command p50 plus the half period the robot holds a command
  on average before its next step applies it;
* tracking RMS in free motion and the held force's mean and std, by the one metrics
  definition (teleop_runs.kinds.compute_metrics) on the telemetry, with the contact force
  f_e taken from the slave's sampled state through the wall's model in both runs (an
  external slave's telemetry has no true f_e; the internal one's is the same function of
  the same state).

The verdicts compare each external run with the internal run of its repeat against the
tolerances below. ``--out`` writes the JSON (default bench/ab/external_vs_internal.json).

    .venv/bin/python bench/bench_external.py --repeats 2 --duration 10
"""
from __future__ import annotations

import argparse
import io
import json
import os
import struct
import sys
import tempfile
import time
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
PATH_SETS = {"path.t_rise": 0.5, "path.rise_time": 4.0}    # the wall is met by ~3 s
EFFORT_LIMIT = 50.0     # N·m, both external robots (external_scenario)
TOLERANCE = {       # external against internal, same repeat
    "tracking_rms_free_motion_rad": ("abs", 5e-3),
    "held_force_mean_Nm": ("rel", 0.02),
    "lost": ("abs", 0),
}


def load(duration: float):
    """The scenario with the run's duration and the shortened path."""
    from teleop_scenario.cli import ArgumentParser, add_scenario_arguments, scenario_from_args
    p = ArgumentParser(prog="bench_external")
    add_scenario_arguments(p)
    argv = ["--duration", str(duration)]
    for key, value in PATH_SETS.items():
        argv += ["--set", f"{key}={value}"]
    return scenario_from_args(p.parse_args(argv))


def launch(scenario, robots: str, bag: Path, timeout: float):
    """One real-time launch (the launcher's report swallowed); its LaunchResult."""
    from teleop_bringup.launch import cli, domain as domains
    from teleop_bringup.launch.params import view_params
    node_params = {}
    if robots == "external":
        scenario = external_scenario(scenario)
        node_params = {f"teleop_robot_{side}": {"arrivals_kept": scenario.steps + 10}
                       for side in ("master", "slave")}
    domain = domains.acquire(dict(os.environ))
    try:
        launcher = cli.Launcher(scenario, "realtime", bag, timeout, True, node_params,
                                view_params("realtime", False), domain=domain)
        with redirect_stdout(io.StringIO()):
            launcher.run()
    finally:
        domain.release()
    return launcher.result


def robot_states(bag: Path, topic: str, joint: str) -> dict[float, float | None]:
    """{position: header stamp (s)} of the robot's JointStates; None for a position seen
    in more than one state (ambiguous)."""
    from mcap.reader import make_reader
    from teleop_channel.joint_state_wire import decode_joint_state
    found: dict[float, float | None] = {}
    with open(bag, "rb") as fh:
        for _, _, m in make_reader(fh).iter_messages(topics=[topic]):
            sec, nsec = struct.unpack_from("<iI", m.data, 4)
            names, position, _ = decode_joint_state(m.data)
            x = position[names.index(joint)]
            found[x] = None if x in found else sec + nsec * 1e-9
    return found


def send_times(bag: Path, topic: str) -> np.ndarray:
    """The commands' publication times (s): the record tap's stamps, in order."""
    from mcap.reader import make_reader
    with open(bag, "rb") as fh:
        return np.array([m.publish_time * 1e-9
                         for _, _, m in make_reader(fh).iter_messages(topics=[topic])])


def quantiles_ms(x: np.ndarray) -> dict:
    return ({"p50": float(np.quantile(x, 0.5) * 1e3), "p99": float(np.quantile(x, 0.99) * 1e3),
             "n": int(x.size)} if x.size else {"p50": None, "p99": None, "n": 0})


def latency(bag: Path, result, tr, side: str, dt: float) -> dict:
    """State stamp -> command arrival at the robot, per step (module doc)."""
    from teleop_bringup.launch.params import robot_topics
    state_topic, command_topic = robot_topics(side)
    states = robot_states(bag, state_topic, f"{side}_joint")
    used = tr.master["x_m"] if side == "master" else tr.slave["x_s"]
    arrivals = np.array(result.summaries.get(f"robot_{side}", {}).get("command_arrivals", []))
    sent = send_times(bag, command_topic)
    out = {"steps": int(len(used)), "commands_arrived": int(len(arrivals)),
           "commands_sent": int(len(sent)),
           "commands_lost_at_robot": int(len(sent) - len(arrivals))}
    if not len(used) == len(arrivals) == len(sent):     # step k's command is not the k-th
        return {**out, "state_to_command_ms": None, "extra_delay_ms": None}
    n = len(used)
    stamps = np.array([states.get(float(x)) or np.nan for x in used[:n]])
    ok = np.isfinite(stamps)
    to_arrival, to_send = (arrivals[:n] - stamps)[ok], (sent[:n] - stamps)[ok]
    out.update(state_to_command_ms=quantiles_ms(to_arrival),
               state_to_send_ms=quantiles_ms(to_send), matched=int(ok.sum()))
    p50 = out["state_to_command_ms"]["p50"]
    out["extra_delay_ms"] = None if p50 is None else p50 + 0.5 * dt * 1e3
    return out


def measure(bag: Path, result, scenario, robots: str) -> dict:
    from teleop_plants.wall import wall_force
    from teleop_runs.bag.reader import read_trajectory
    from teleop_runs.kinds import compute_metrics
    tr = read_trajectory(bag)
    late = np.concatenate([tr.master["lateness"], tr.slave["lateness"]])
    lost = sum(max(0, n - result.received.get(t, 0)) for t, n in result.sent.items())
    cols = dict(tr.table())
    wall = scenario.wall
    cols["f_e"] = np.array([wall_force(wall, x, v) for x, v in zip(cols["x_s"], cols["v_s"])])
    m = compute_metrics(cols, scenario)
    out = {"robots": robots, "status": result.status, "error": result.error,
           "wall_time_s": round(result.wall_time, 2), "lost": lost,
           "lateness_p99_ms": float(np.quantile(late, 0.99) * 1e3),
           "lateness_max_ms": float(np.max(late) * 1e3),
           "tracking_rms_free_motion_rad": m.tracking_rms,
           "held_force_mean_Nm": m.hold_force_mean, "held_force_std_Nm": m.hold_force_std,
           "first_contact_s": m.first_contact}
    if robots == "external":
        out["latency"] = {side: latency(bag, result, tr, side, scenario.dt)
                          for side in ("master", "slave")}
        out["robots_summary"] = {side: {k: result.summaries.get(f"robot_{side}", {}).get(k)
                                        for k in ("steps", "catch_up_steps", "stale_steps",
                                                  "superseded", "bad_commands")}
                                 for side in ("master", "slave")}
    return out


def external_scenario(scenario):
    """``--robots external``'s scenario with the effort limit at EFFORT_LIMIT on both sides:
    the launcher's default (5 N·m) would clamp the slave's push on the wall below the held
    force of the internal run (6.9 N·m), which is then no comparison."""
    from teleop_bringup.launch.params import with_external_robots
    from teleop_scenario.config import Scenario
    sc = with_external_robots(scenario)
    section = {side: dict(v, effort_limit=[EFFORT_LIMIT] * len(v["joints"]))
               for side, v in sc.values["hardware"].items()}
    return Scenario(dict(sc.values, hardware=section))


def verdict(internal: dict, external: dict) -> dict:
    """Each toleranced quantity: the two values, the difference and whether it is within."""
    out = {}
    for key, (kind, tol) in TOLERANCE.items():
        a, b = internal[key], external[key]
        diff = b - a if kind == "abs" else (b - a) / a if a else float("inf")
        out[key] = {"internal": a, "external": b, "difference": diff, "tolerance": tol,
                    "kind": kind, "within": bool(abs(diff) <= tol)}
    return out


def ratios(internal: dict, external: dict) -> dict:
    """External over internal, same repeat (no tolerance: what the external path costs)."""
    return {key: external[key] / internal[key] if internal[key] else None
            for key in ("lateness_p99_ms", "tracking_rms_free_motion_rad",
                        "held_force_std_Nm")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--out", type=Path, default=HERE / "ab" / "external_vs_internal.json")
    args = ap.parse_args(argv)
    if args.repeats < 1 or not args.duration > 4.0:
        print("bench_external: --repeats >= 1 and --duration > 4 s", file=sys.stderr)
        return 2
    scenario = load(args.duration)
    runs, pairs, pair_ratios = [], [], []
    with tempfile.TemporaryDirectory(prefix="bench-external-") as tmp:
        for r in range(args.repeats):
            order = ("internal", "external") if r % 2 == 0 else ("external", "internal")
            pair = {}
            for robots in order:
                bag = Path(tmp) / f"{robots}_{r}.mcap"
                load_before = os.getloadavg()[0]
                result = launch(scenario, robots, bag, 120.0 + 3 * args.duration)
                row = measure(bag, result, scenario, robots) if bag.exists() else {
                    "robots": robots, "status": result.status, "error": result.error}
                row.update(repeat=r, load_before=round(load_before, 2))
                print(json.dumps({k: v for k, v in row.items() if k != "robots_summary"}),
                      file=sys.stderr, flush=True)
                runs.append(row)
                pair[robots] = row
                bag.unlink(missing_ok=True)
            if all(p.get("status") == 0 for p in pair.values()):
                pairs.append(verdict(pair["internal"], pair["external"]))
                pair_ratios.append(ratios(pair["internal"], pair["external"]))
    ext = [r for r in runs if r["robots"] == "external" and r.get("status") == 0]
    summary = {
        "when": time.strftime("%Y-%m-%d %H:%M:%S"), "repeats": args.repeats,
        "duration_s": args.duration, "path": PATH_SETS, "tolerance": TOLERANCE,
        "effort_limit_Nm": EFFORT_LIMIT,
        "runs": runs, "verdicts": pairs, "ratios_external_over_internal": pair_ratios,
        "all_within": bool(pairs) and all(v["within"] for p in pairs for v in p.values()),
        "median": {robots: {k: float(np.median([r[k] for r in runs
                                                  if r["robots"] == robots
                                                  and r.get("status") == 0]))
                            for k in ("lateness_p99_ms", "tracking_rms_free_motion_rad",
                                      "held_force_mean_Nm")}
                   for robots in ("internal", "external")
                   if any(r["robots"] == robots and r.get("status") == 0 for r in runs)},
        "latency_median_ms": {side: {q: float(np.median(v)) if v else None for q, v in (
            (q, [r["latency"][side]["state_to_command_ms"][q] for r in ext
                 if r["latency"][side]["state_to_command_ms"]]) for q in ("p50", "p99"))}
            for side in ("master", "slave")},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
