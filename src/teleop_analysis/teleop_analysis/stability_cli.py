"""teleop-stability: Llewellyn's absolute-stability check of the scenario's two-port.

Examples::

    teleop-stability                                  # paper.yaml, derived form, verdict
    teleop-stability --form printed --max-delay --json
    teleop-stability --band 1e-3:100 --set channel.T1=0.01 --set channel.T2=0.01
    teleop-stability --plot eta.png
    teleop-stability --compare-forms --plot docs/figures/eta_paper.png
    teleop-stability --map channel.round_trip master.impedance.c_bar \\
        --map-range 0:0.2:21 0.05:5:21:log --plot map.png

Exit status: 0 when the check ran (the verdict is in the output, whatever it is), 2 on a bad
scenario or argument (one line on stderr).  Frequencies are angular, in rad/s; delays in s.
The analysis is continuous-time: delays given with ``--map`` or found by ``--max-delay`` are
continuous, while ``--set channel.T1=...`` goes through the scenario's validation (whole
samples of dt).
"""
from __future__ import annotations

import copy
import json
import math
import sys
from dataclasses import dataclass, field
from typing import Any
from collections.abc import Mapping, Sequence

import numpy as np

from teleop_scenario.cli import ArgumentParser, Exit, add_scenario_arguments, command

from .hybrid import FORMS, LoopModel
from .llewellyn import (DEFAULT_OMEGA_MIN, DEFAULT_POINTS, DELAY_KEYS, LlewellynResult,
                        StabilityMap, apply_key, check, default_band, max_round_trip_delay,
                        stability_map)

PROG = "teleop-stability"


def _config():
    """The scenario loader module."""
    from teleop_scenario import config
    return config


def config_error() -> type[Exception]:
    return _config().ConfigError


# ---- where the loop's parameters come from ---------------------------------------------------
@dataclass
class ScenarioSource:
    """A scenario file plus selections and overrides; builds loop models for extra keys.

    ``model(extra)`` applies scenario keys in ``extra`` to the file's raw values and validates
    them exactly as ``load_scenario`` does (so ``slave.nominal.m_hat`` still drags the
    observer's null model along, and the case scaling applies once); the delay keys
    (channel.T1, channel.T2, channel.round_trip) are set on the linear model afterwards, as
    continuous values.
    """

    config: str | None = None
    case: str | None = None
    controller: str | None = None
    overrides: Sequence[str] = ()
    split: float = 0.5
    _raw: dict[str, Any] | None = field(default=None, repr=False)

    def raw(self) -> dict[str, Any]:
        if self._raw is None:
            cfg = _config()
            data = cfg.read_yaml(self.config if self.config is not None
                                 else cfg.default_config_path())
            for item in self.overrides:
                key, value = cfg.parse_set(item)
                cfg.apply_override(data, key, value)
            if self.case is not None:
                data["case"] = self.case
            if self.controller is not None:
                data["controller"] = self.controller
            cfg.scenario_from_values(data)              # validate once, fail early
            self._raw = data
        return self._raw

    def scenario(self, extra: Mapping[str, Any] | None = None, *,
                 continuous_delays: bool = False):
        """The validated Scenario with ``extra`` applied.

        Delay keys go into the scenario too (then they must be whole samples of dt, as the
        simulator needs; channel.round_trip is split by ``split``) unless
        ``continuous_delays``, in which case they are left for :meth:`model`.
        """
        cfg = _config()
        data = copy.deepcopy(self.raw())
        for key, value in (extra or {}).items():
            if key not in DELAY_KEYS:
                cfg.apply_override(data, key, value)
            elif not continuous_delays:
                if key == "channel.round_trip":
                    cfg.apply_override(data, "channel.T1", self.split * value)
                    cfg.apply_override(data, "channel.T2", (1.0 - self.split) * value)
                else:
                    cfg.apply_override(data, key, value)
        return cfg.scenario_from_values(data)

    def model(self, extra: Mapping[str, Any] | None = None) -> LoopModel:
        extra = dict(extra or {})
        m = LoopModel.from_scenario(self.scenario(extra, continuous_delays=True))
        for key in DELAY_KEYS:
            if key in extra:
                try:
                    m = apply_key(m, key, extra[key], self.split)
                except ValueError as err:
                    raise config_error()(str(err)) from None
        return m

    def base_value(self, key: str) -> float:
        v = self.scenario().values
        if key == "channel.round_trip":
            return float(v["channel"]["T1"] + v["channel"]["T2"])
        node: Any = v
        for part in key.split("."):
            if not isinstance(node, Mapping) or part not in node:
                raise config_error()(f"--map {key}: unknown key")
            node = node[part]
        if isinstance(node, bool) or not isinstance(node, (int, float)):
            raise config_error()(f"--map {key} = {node!r}: not a numeric key")
        return float(node)


# ---- argument parsing -------------------------------------------------------------------------
def parse_band(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(t) for t in text.split(":"))
    except ValueError:
        raise ValueError(f"--band {text!r}: expected WMIN:WMAX in rad/s, e.g. 1e-3:3141") \
            from None
    if not (0 < lo < hi) or not math.isfinite(hi):
        raise ValueError(f"--band {text!r}: need 0 < WMIN < WMAX < inf (rad/s)")
    return lo, hi


def parse_range(text: str, key: str) -> np.ndarray:
    """LO:HI[:N[:lin|log]] -> the grid values of one map axis."""
    parts = text.split(":")
    if not 2 <= len(parts) <= 4:
        raise ValueError(f"--map-range {text!r}: expected LO:HI[:N[:lin|log]]")
    try:
        lo, hi = float(parts[0]), float(parts[1])
        n = int(parts[2]) if len(parts) > 2 else 21
    except ValueError:
        raise ValueError(f"--map-range {text!r}: expected LO:HI[:N[:lin|log]]") from None
    scale = parts[3] if len(parts) > 3 else "lin"
    if scale not in ("lin", "log") or n < 1 or not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"--map-range {text!r}: expected LO:HI[:N[:lin|log]], N >= 1")
    if scale == "log":
        if lo <= 0 or hi <= 0:
            raise ValueError(f"--map-range {text!r}: a log range needs LO, HI > 0")
        return np.geomspace(lo, hi, n)
    return np.linspace(lo, hi, n)


def default_range(source: ScenarioSource, key: str) -> np.ndarray:
    if key in DELAY_KEYS:
        return np.linspace(0.0, 0.2, 21)
    base = source.base_value(key)
    if base > 0:
        return np.geomspace(base / 10.0, base * 10.0, 21)
    return np.linspace(0.0, 1.0, 21)


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog=PROG, description="Check Llewellyn's absolute-stability conditions on the "
        "hybrid matrix H(jω) of the teleoperator (eq. 34): as printed in eq. (36) or derived "
        "from the loop as implemented. Frequencies in rad/s, delays in s. Exit status: 0 "
        "the check ran (whatever its verdict), 2 bad input (one line on stderr).")
    add_scenario_arguments(p, options=("config", "case", "controller", "set"))
    p.add_argument("--form", choices=FORMS, default="derived",
                   help="printed: eq. (36) as printed; derived: the loop as implemented "
                        "(default); ideal: targets exact, F̂ = F")
    p.add_argument("--band", metavar="WMIN:WMAX",
                   help=f"frequency band in rad/s (default {DEFAULT_OMEGA_MIN:g}:π/dt)")
    p.add_argument("--points", type=int, default=DEFAULT_POINTS, metavar="N",
                   help=f"log-spaced frequencies in the band (default {DEFAULT_POINTS})")
    p.add_argument("--plot", metavar="PNG", help="draw η(ω), Re h11, Re h22 (or, with --map, "
                                                 "the absolutely stable region)")
    p.add_argument("--compare-forms", action="store_true",
                   help="with --plot: overlay the printed, ideal and derived forms")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--max-delay", action="store_true",
                   help="bisect the largest round-trip delay T1 + T2 (s) that keeps the "
                        "criterion")
    p.add_argument("--split", type=float, default=0.5, metavar="F",
                   help="T1 = F·(T1 + T2) for --max-delay and channel.round_trip (default 0.5)")
    p.add_argument("--map", nargs=2, metavar=("X", "Y"),
                   help="grid two scenario keys (e.g. channel.round_trip "
                        "master.impedance.c_bar, or slave.observer.gain slave.impedance.k_bar)")
    p.add_argument("--map-range", nargs=2, metavar=("XRANGE", "YRANGE"),
                   help="LO:HI[:N[:lin|log]] for X and Y (default: delays 0:0.2:21, other "
                        "keys base/10:base*10:21:log)")
    return p


# ---- output -------------------------------------------------------------------------------
def _fmt(v: float | None, unit: str = "", spec: str = ".6g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v:{spec}}{unit}"


def summary(r: LlewellynResult, source: ScenarioSource, model: LoopModel) -> list[str]:
    yes = lambda b: "holds" if b else "FAILS"        # noqa: E731
    lines = [
        f"{PROG}: form {r.form}, controller {model.controller}, "
        f"T1 = {model.T1:g} s, T2 = {model.T2:g} s, band {r.band[0]:g}:{r.band[1]:.6g} rad/s, "
        f"{r.points} points",
        f"  Re h11 >= 0 : {yes(r.re_h11_nonnegative)} (min {_fmt(r.re_h11_min)} at "
        f"{_fmt(r.re_h11_min_omega, ' rad/s', '.5g')})",
        f"  Re h22 >= 0 : {yes(r.re_h22_nonnegative)} (min {_fmt(r.re_h22_min)} at "
        f"{_fmt(r.re_h22_min_omega, ' rad/s', '.5g')})",
        f"  eta >= 1    : {yes(r.eta_at_least_one)} (eta_min {_fmt(r.eta_min, '', '.8g')} at "
        f"{_fmt(r.worst_omega, ' rad/s', '.5g')})",
        f"  poles       : {yes(r.poles_ok)} ({r.poles.detail})",
    ]
    if not (r.re_h11_nonnegative and r.re_h22_nonnegative and r.eta_at_least_one):
        lines.append(f"  (b), (c) hold from {r.band[0]:g} rad/s up to "
                     f"{_fmt(r.holds_up_to, ' rad/s', '.5g')}; first violation at "
                     f"{_fmt(r.first_violation_omega, ' rad/s', '.5g')}")
    verdict = "ABSOLUTELY STABLE" if r.absolutely_stable else "NOT absolutely stable"
    lines.append(f"verdict: {verdict} over {r.band[0]:g}:{r.band[1]:.6g} rad/s")
    return lines


def plot_eta(results, path: str, title: str) -> None:
    """η(ω), η − 1 (symlog, to see the sign where η → 1) and Re h11, Re h22 over ω.

    ``results``: one :class:`LlewellynResult` or a list of (label, result) to overlay.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if isinstance(results, LlewellynResult):
        results = [(results.form, results)]
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7.0, 7.6), sharex=True, dpi=80)
    lo, hi = 0.0, 2.0
    for i, (label, r) in enumerate(results):
        col = f"C{i}"
        eta = np.where(np.isfinite(r.eta), r.eta, np.nan)
        a1.semilogx(r.omega, eta, lw=0.9, color=col, label=f"η, {label}")
        if math.isfinite(r.worst_omega):
            a1.plot([r.worst_omega], [r.eta_min], "v", color=col, ms=5,
                    label=f"min η = {r.eta_min:.3g} at {r.worst_omega:.3g} rad/s")
        a2.semilogx(r.omega, eta - 1.0, lw=0.9, color=col, label=f"η − 1, {label}")
        a3.semilogx(r.omega, r.re_h11, lw=0.9, color=col, label=f"Re h11, {label}")
        a3.semilogx(r.omega, r.re_h22, lw=0.9, color=col, ls="--", label=f"Re h22, {label}")
        if np.isfinite(eta).any():
            lo, hi = min(lo, float(np.nanmin(eta))), max(hi, float(np.nanmax(eta)))
    a1.axhline(1.0, color="k", lw=0.8, ls=":", label="η = 1")
    a1.set_ylim(max(lo, -3.0) - 0.1, min(hi, 5.0) + 0.1)
    a1.set_ylabel("η (dimensionless)")
    a1.set_title(title, fontsize=9)
    a2.axhline(0.0, color="k", lw=0.8, ls=":")
    a2.set_yscale("symlog", linthresh=1e-9)
    a2.set_yticks([-1.0, -1e-4, -1e-8, 0.0, 1e-8, 1e-4, 1.0, 1e2])
    a2.set_ylabel("η − 1 (symlog)")
    a3.axhline(0.0, color="k", lw=0.8, ls=":")
    a3.set_yscale("symlog", linthresh=1e-3)
    a3.set_xlabel("ω (rad/s)")
    a3.set_ylabel("Re h11 (N·m·s/rad),\nRe h22 (rad/(N·m·s))")
    for a in (a1, a2, a3):
        a.grid(True, which="major", alpha=0.3)
        a.legend(loc="best", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_map(mp: StabilityMap, path: str, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch
    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=90)
    code = mp.stable.astype(int)
    cmap = ListedColormap(["#f4c7c3", "#b7e1cd"])
    ax.pcolormesh(mp.values_x, mp.values_y, code, cmap=cmap, vmin=0, vmax=1, shading="nearest")
    for which, style in ((~mp.poles_ok, "x"),):
        iy, ix = np.nonzero(which)
        if iy.size:
            ax.plot(mp.values_x[ix], mp.values_y[iy], style, color="0.3", ms=3)
    for vals, setter in ((mp.values_x, ax.set_xscale), (mp.values_y, ax.set_yscale)):
        if vals.size > 2 and np.all(vals > 0) and np.allclose(np.diff(np.log(vals)),
                                                             np.log(vals[1] / vals[0])):
            setter("log")
    unit = lambda k: " (s)" if k in DELAY_KEYS else ""   # noqa: E731
    ax.set_xlabel(mp.param_x + unit(mp.param_x))
    ax.set_ylabel(mp.param_y + unit(mp.param_y))
    ax.set_title(title, fontsize=9)
    handles = [Patch(color="#b7e1cd", label="absolutely stable"),
               Patch(color="#f4c7c3", label="not absolutely stable")]
    if (~mp.poles_ok).any():
        handles.append(plt.Line2D([], [], ls="", marker="x", color="0.3",
                                  label="pole condition fails"))
    ax.legend(handles=handles, loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# ---- main ---------------------------------------------------------------------------------
def _fail(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return Exit.BAD_INPUT


def _arm_scenario(args):
    """The scenario if it declares n-joint arms (teleop_scenario.arm), else None."""
    if args.config is None:
        return None
    from teleop_scenario.kinds import ARM, kind
    from teleop_scenario.config import load_scenario
    sc = load_scenario(args.config, case=args.case, controller=args.controller,
                       overrides=list(args.overrides))
    return sc if kind(sc) == ARM else None


def _main_njoint(args, scenario) -> int:
    from . import njoint_stability
    r = njoint_stability.report(scenario, max_delay=args.max_delay,
                                points=min(args.points, 2000),
                                progress=None if args.json else
                                (lambda line: print(f"{PROG}: {line}", file=sys.stderr)))
    if args.json:
        print(json.dumps(r, indent=2))
    else:
        print("\n".join(f"{PROG}: {line}" if i == 0 else line
                        for i, line in enumerate(njoint_stability.text(r))))
    return Exit.OK


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    ConfigError = config_error()
    try:
        arm = _arm_scenario(args)
        if arm is not None:              # n-joint arms: teleop_analysis.njoint_stability
            return _main_njoint(args, arm)
        band = parse_band(args.band) if args.band else None
        if args.points < 2:
            raise ValueError(f"--points {args.points}: need at least 2")
        if not 0.0 <= args.split <= 1.0:
            raise ValueError(f"--split {args.split!r}: must lie in [0, 1]")
        source = ScenarioSource(args.config, args.case, args.controller, tuple(args.overrides),
                                split=args.split)
        model = source.model()
        band = band if band is not None else default_band(model)
        out: dict[str, Any] = {}
        title = (f"{args.form} form, {model.controller}, case {source.scenario().case}, "
                 f"T1 + T2 = {model.round_trip:g} s")
        if args.map:
            xk, yk = args.map
            if args.map_range:
                vx, vy = parse_range(args.map_range[0], xk), parse_range(args.map_range[1], yk)
            else:
                vx, vy = default_range(source, xk), default_range(source, yk)
            source.model({xk: float(vx[0]), yk: float(vy[0])})     # key errors: exit 2
            mp = stability_map(xk, vx, yk, vy, source=source, form=args.form, band=band,
                               points=min(args.points, 2000), split=args.split)
            out["map"] = mp.to_dict()
            if args.plot:
                plot_map(mp, args.plot, f"Llewellyn, {args.form} form, {model.controller}, "
                         f"band {band[0]:g}:{band[1]:.4g} rad/s")
        result = check(model, args.form, band, args.points)
        out.update(result.to_dict())
        out.update(case=source.scenario().case, controller=model.controller,
                   T1=model.T1, T2=model.T2)
        if args.max_delay:
            md = max_round_trip_delay(model, args.form, split=args.split, band=band,
                                      points=min(args.points, 2000))
            out["max_round_trip_delay"] = md.max_round_trip_delay
            out["max_delay"] = {"holds_without_delay": md.holds_without_delay,
                                "bracket": [b if math.isfinite(b) else None
                                            for b in md.bracket],
                                "split": md.split, "evaluations": md.evaluations,
                                "limiting": md.limiting}
        if args.plot and not args.map:
            if args.compare_forms:
                results = [(f, result if f == args.form else check(model, f, band, args.points))
                           for f in ("printed", "ideal", "derived")]
                plot_eta(results, args.plot, title.replace(f"{args.form} form", "all forms"))
            else:
                plot_eta(result, args.plot, title)
    except ConfigError as err:
        return _fail(str(err))
    except ValueError as err:
        return _fail(str(err))
    if args.json:
        print(json.dumps(out, allow_nan=False, default=_json_default))
        return Exit.OK
    for line in summary(result, source, model):
        print(line)
    if args.max_delay:
        md_line = (f"max round-trip delay T1 + T2 = {out['max_round_trip_delay']:.6g} s "
                   f"(split {args.split:g})")
        if not out["max_delay"]["holds_without_delay"]:
            md_line += ": the criterion fails already without delay"
        print(md_line + f"; limiting: {out['max_delay']['limiting']}")
    if args.map:
        m = out["map"]
        print(f"map {m['param_x']} x {m['param_y']}: {100 * m['stable_fraction']:.1f} % of "
              f"{len(m['values_x'])} x {len(m['values_y'])} points absolutely stable")
    if args.plot:
        print(f"{PROG}: wrote {args.plot}")
    return Exit.OK


def _json_default(o: Any) -> Any:
    if isinstance(o, (np.bool_,)):
        return bool(o)
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


if __name__ == "__main__":
    sys.exit(main())
