r"""Stability of the n-joint loop: does it decouple per joint, Llewellyn where it does, the
time-domain max-delay bisection where it does not (docs/stability.md, "n joints").

Linearised about an operating point (q*, q' = 0) — by default the held push of the
scenario: the slave's tip on the wall at the hold target's height — each side is

    M* δq'' + G* δq + D δq' = δtau + σ f,    M* = M(q*),  G* = ∂g/∂q (q*)

(the Coriolis terms are quadratic in q' and vanish to first order). The law brings in
μ M* (its model, μ = m_scale), μ G* δq (its bias, linearised) and γ D; the momentum
observer μ_o M*, μ_o G*, γ_o D. Every other matrix of the loop (targets, gains, observer
gains, the scale factors) is diagonal, so the loop is n independent two-ports — joint i
the 1-DOF loop of teleop_analysis.hybrid with m = M*_ii, c = D_i — exactly when

* M*(q*) is diagonal on both sides (the estimation error reaches the joints through M*^-1),
* and G*(q*) is diagonal, or cancels (exact models μ = μ_o = 1; or no gravity).

Then Llewellyn's criterion applies per joint (:func:`per_joint_llewellyn`, the derived
form). Otherwise the two-port criterion does not apply to the loop; what does apply:

* the ideal form per joint (F̂ = F: the closed loop is the diagonal targets, decoupled
  whatever M(q)): the paper's idealised statement, independent of the robot;
* :func:`max_delay_time_domain`: bisection of the largest delay T1 = T2 = T (whole
  samples) for which the full nonlinear run (teleop_runs.sim, MuJoCo contact and all)
  stays bounded, keeps sustained contact without contact oscillation in the held-contact
  window (teleop_runs.phases, teleop_runs.criteria) and comes to rest after the release —
  evidence, not a certificate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any
from collections.abc import Callable

import numpy as np

from teleop_plants.arm import gravity_torque, inertia_matrix, inverse_kinematics_2
from teleop_scenario import arm as arm_scenario

from .hybrid import LoopModel, SideModel

DECOUPLED_RTOL = 1e-9   # |off-diagonal| <= this × the diagonal scale counts as zero


def operating_point(scenario) -> np.ndarray:
    """q* (rad) of the held push: the slave's tip centre on the wall (x_w - radius) at the
    height of the path's ``hold`` phase (its last waypoint otherwise), in the elbow branch
    of the start. Two-link arms (closed-form inverse kinematics)."""
    path, wall = arm_scenario.task_path(scenario), arm_scenario.wall_spec(scenario)
    windows = path.windows()
    t = windows["hold"][0] if "hold" in windows else path.times[-1]
    y = path.target(t)[1]
    arm = arm_scenario.arm_params(scenario, "slave")
    q0 = arm_scenario.initial_angles(scenario, "slave")
    return inverse_kinematics_2(arm, (wall.x_w - wall.radius, y), elbow_up=q0[1] >= 0.0)


def gravity_stiffness(arm, q: np.ndarray, gravity: float, h: float = 1e-6) -> np.ndarray:
    """G* = ∂g/∂q at q (n × n, N·m/rad), central differences."""
    n = arm.n
    G = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        G[:, j] = (gravity_torque(arm, q + e, gravity)
                   - gravity_torque(arm, q - e, gravity)) / (2 * h)
    return G


def _off_diagonal(A: np.ndarray) -> float:
    """max |A_ij| / sqrt(|A_ii A_jj|) over i != j (0 for n = 1)."""
    n = len(A)
    worst = 0.0
    for i in range(n):
        for j in range(n):
            if i != j:
                scale = math.sqrt(abs(A[i, i] * A[j, j])) or 1.0
                worst = max(worst, abs(A[i, j]) / scale)
    return worst


@dataclass
class Coupling:
    """What couples the linearised loop at q* (module doc)."""

    q_star: list[float]
    sides: dict[str, dict[str, Any]] = field(default_factory=dict)
    decoupled: bool = False
    reason: str = ""

    def to_dict(self) -> dict:
        return {"q_star": self.q_star, "sides": self.sides, "decoupled": self.decoupled,
                "reason": self.reason}


def coupling(scenario, q_star: np.ndarray | None = None) -> Coupling:
    """The linearised loop's coupling at q* (default :func:`operating_point`)."""
    q = np.asarray(operating_point(scenario) if q_star is None else q_star, dtype=float)
    g = arm_scenario.gravity(scenario)
    out = Coupling(q_star=q.tolist())
    reasons = []
    for side in ("master", "slave"):
        arm = arm_scenario.arm_params(scenario, side)
        qs = q if side == "slave" else q / scenario.kp
        M, G = inertia_matrix(arm, qs), gravity_stiffness(arm, qs, g)
        v = scenario.values[side]
        mu, mu_o = v["nominal"]["m_scale"], v["observer"]["m_scale"]
        g_residual = abs(1.0 - mu) + abs(1.0 - mu_o)
        m_off, g_off = _off_diagonal(M), _off_diagonal(G) if np.any(G) else 0.0
        out.sides[side] = {"q": qs.tolist(), "M": M.tolist(), "G": G.tolist(),
                           "M_coupling": m_off, "G_coupling": g_off,
                           "model_exact": g_residual == 0.0}
        if m_off > DECOUPLED_RTOL:
            reasons.append(f"{side}: M(q*) is not diagonal (|M_ij|/sqrt(M_ii M_jj) = "
                           f"{m_off:.3g})")
        if g_off > DECOUPLED_RTOL and g_residual > 0.0:
            reasons.append(f"{side}: the gravity stiffness G(q*) is not diagonal "
                           f"({g_off:.3g}) and the model is not exact")
    out.decoupled = not reasons
    out.reason = "; ".join(reasons) if reasons else "M(q*) and G(q*) diagonal (or cancelled)"
    return out


def joint_loop(scenario, joint: int, q_star: np.ndarray | None = None) -> LoopModel:
    """The 1-DOF loop of joint ``joint`` at q* (teleop_analysis.hybrid): m = M*_ii, c = D_i,
    the models' scales, the joint's targets, observer and sliding gains. Exact only where
    the loop decouples (:func:`coupling`)."""
    q = np.asarray(operating_point(scenario) if q_star is None else q_star, dtype=float)
    sides = {}
    for side in ("master", "slave"):
        arm = arm_scenario.arm_params(scenario, side)
        qs = q if side == "slave" else q / scenario.kp
        m = float(inertia_matrix(arm, qs)[joint, joint])
        c = float(arm.damping[joint])
        v = scenario.values[side]
        nom, obs = v["nominal"], v["observer"]
        imp, sl = v["impedance"], v["sliding"]
        sides[side] = SideModel(
            m=m, c=c, m_hat=nom["m_scale"] * m, c_hat=nom["c_scale"] * c,
            obs_m_hat=obs["m_scale"] * m, obs_c_hat=obs["c_scale"] * c,
            L=float(obs["gain"][joint]), m_bar=float(imp["m_bar"][joint]),
            c_bar=float(imp["c_bar"][joint]), k_bar=float(imp["k_bar"][joint]),
            k_g=float(sl["k_g"][joint]), phi=float(sl["phi"][joint]))
    ch = scenario.values["channel"]
    return LoopModel(sides["master"], sides["slave"], kp=scenario.kp, kf=scenario.kf,
                     T1=float(ch["T1"]), T2=float(ch["T2"]),
                     controller=scenario.controller if scenario.controller in
                     ("impedance", "smc") else "impedance", dt=scenario.dt)


def per_joint_llewellyn(scenario, form: str, q_star=None, points: int = 2000,
                        max_delay: bool = False) -> list[dict]:
    """Llewellyn's criterion on each joint's two-port (``form`` derived or ideal); with
    ``max_delay`` also each joint's largest round trip (s)."""
    from .llewellyn import check, max_round_trip_delay
    out = []
    for i, joint in enumerate(arm_scenario.joints(scenario)):
        model = joint_loop(scenario, i, q_star)
        r = check(model, form, points=points)
        row = {"joint": joint, "form": form, "absolutely_stable": bool(r.absolutely_stable),
               "eta_min": float(r.eta_min)}
        if max_delay:
            md = max_round_trip_delay(model, form, points=min(points, 2000))
            row["max_round_trip_delay"] = md.max_round_trip_delay
        out.append(row)
    return out


def theory(scenario, controller: str):
    """What the analysis certifies on an arm scenario for ``controller``, at its own
    parameters (its delays aside): a :class:`teleop_analysis.compare.maxdelay.Theory`
    (``bound_rt`` the round trip in s, inf: any; None: no analysis applies, and
    ``source`` says why).

    * impedance, smc: Llewellyn per joint (derived form, the smallest joint's largest
      round trip) where the linearised loop decouples at q* (:func:`coupling`); otherwise
      no bound (the two-port criterion does not apply to the coupled loop);
    * pd: per joint 4 B_m,i B_s,i >= K_m,i K_s,i T² with K_s = κ K_m (docs/derivation.md
      §14.5: of the loop linearised about rest): the smallest joint's 2 sqrt(B_m B_s /
      (K_m K_s)); no bound where the springs are not proportional;
    * wave, tdpa: passive per joint at any (constant, for wave) delay with the arms'
      gravity compensated exactly (§14.1-14.3: the model's m_scale 1 on both sides);
      no bound otherwise."""
    from teleop_control import pd
    from .compare.maxdelay import Theory
    values = dict(scenario.values, controller=controller)
    if controller in ("impedance", "smc"):
        c = coupling(scenario)
        if not c.decoupled:
            return Theory(controller, None, "none (Llewellyn per joint needs the linearised "
                          "loop to decouple per joint at the held push, and it does not): "
                          + c.reason)
        sc = type(scenario)(values)
        rows = per_joint_llewellyn(sc, "derived", max_delay=True)
        return Theory(controller, min(r["max_round_trip_delay"] for r in rows),
                      "Llewellyn per joint (derived form, linearised at the held push)")
    if controller == "pd":
        if not pd.springs_proportional(values):
            return Theory(controller, None, "none (the damping condition needs k_s = κ k_m "
                          "with one κ for every joint)")
        g = values["pd"]
        bound = min(math.inf if km * ks == 0.0 else 2.0 * math.sqrt(bm * bs / (km * ks))
                    for bm, bs, km, ks in zip(g["b_m"], g["b_s"], g["k_m"], g["k_s"]))
        return Theory(controller, bound, "damping condition per joint 4 b_m b_s >= k_m k_s "
                      "T² (linearised about rest, sufficient)")
    if controller in ("wave", "tdpa"):
        scales = [scenario.values[side]["nominal"]["m_scale"] for side in ("master", "slave")]
        if any(s != 1.0 for s in scales):
            return Theory(controller, None, "none (passivity per joint needs the gravity "
                          "compensated exactly: the model's m_scale is not 1)")
        return Theory(controller, math.inf,
                      "wave channel passive per joint at any constant delay"
                      if controller == "wave" else "passivity enforced per joint by the "
                      "observers and controllers at any delay, constant or not")
    return Theory(controller, None, "no analysis")


# ---- the time-domain max-delay bisection ----------------------------------------------------
REST_WINDOW = 3.0      # s at the end of the run: the arms must have come to rest there
REST_SPEED = 0.05      # rad/s: the largest joint speed "at rest"


def delayed_scenario(scenario, delay_steps: int):
    """The scenario with T1 = T2 = delay_steps · dt, its case's model kept."""
    from teleop_scenario.config import scenario_from_values
    values = {k: v for k, v in scenario.values.items()}
    values["channel"] = dict(values["channel"], T1=delay_steps * scenario.dt,
                             T2=delay_steps * scenario.dt)
    values["cases"] = {scenario.case: {"m_hat_scale": 1.0, "c_hat_scale": 1.0}}
    return scenario_from_values(values)


def verdict(metrics, cols, scenario) -> tuple[str, str]:
    """(mode, why) of an arm run, in the words of teleop_runs.criteria and on the windows
    of teleop_runs.phases (the 1-DOF documents' definitions). ``mode`` is "" when the run
    passes: not diverged, *sustained contact* in the held-contact window, no *contact
    oscillation* there, and every joint of both arms slower than REST_SPEED over the last
    REST_WINDOW s; otherwise the first of "diverged", "no contact", "contact lost",
    "contact oscillation", "not at rest" that fails (the 1-DOF criterion's words,
    teleop_analysis.compare.measures.failure_mode, and the arm's rest). ``why`` says it
    with its numbers."""
    from teleop_plants.joint_layouts import joint_field
    from teleop_runs.criteria import CRITERIA
    m = metrics
    if m.diverged:
        return "diverged", "diverged"
    mode = m.held_contact_failure
    if mode == "no contact":
        return mode, "no contact" if not m.contact else "no held-contact window"
    if mode == "contact lost":
        return mode, (f"no sustained contact in the held window "
                      f"({m.hold_contact_fraction:.1%} < {CRITERIA.contact_kept:.0%} of it "
                      f"in contact)")
    note = f", held force {m.hold_force_mean:.3g} ± {m.hold_force_std:.3g} N"
    if mode == "contact oscillation":
        return mode, (f"contact oscillation in the held window (std > "
                      f"{CRITERIA.oscillation_cv:.0%} of the mean){note}")
    t = cols["t"]
    rest = t >= t[-1] - REST_WINDOW
    speed = 0.0
    for j in arm_scenario.joints(scenario):
        speed = max(speed, float(np.max(np.abs(cols[joint_field("v_m", j)][rest]))),
                    float(np.max(np.abs(cols[joint_field("v_s", j)][rest]))))
    if speed > REST_SPEED:
        return "not at rest", f"not at rest at the end (joint speed {speed:.3g} rad/s){note}"
    return "", f"bounded, sustained contact, at rest at the end{note}"


def run_verdict(scenario) -> tuple[str, str]:
    """(mode, why) of :func:`verdict` on the reference simulator's run of ``scenario``
    (teleop_runs.sim.run_reference, its own delays)."""
    from teleop_runs.kinds import compute_metrics
    from teleop_runs.sim import run_reference
    result = run_reference(scenario)
    if result.diverged:
        return "diverged", f"diverged at t = {result.diverged_at:.3f} s"
    cols = result.trajectory.table()
    return verdict(compute_metrics(cols, scenario), cols, scenario)


def run_failure(scenario) -> str:
    """The failure mode of :func:`run_verdict` ("" passes): the arm's criterion in the
    form the round-trip bisection (teleop_analysis.compare.maxdelay.max_delay) takes."""
    return run_verdict(scenario)[0]


def bounded_run(scenario, delay_steps: int) -> tuple[bool, str]:
    """Run the scenario with T1 = T2 = delay_steps · dt on the reference simulator:
    (stable, why) by :func:`verdict`."""
    mode, why = run_verdict(delayed_scenario(scenario, delay_steps))
    return mode == "", why


@dataclass
class TimeDomainMaxDelay:
    max_delay: float | None              # s, T1 = T2 (one way); None: unstable at lo
    bracket: tuple[float, float]         # (stable, unstable) s
    evaluations: list[tuple[float, bool, str]]

    def to_dict(self) -> dict:
        return {"max_one_way_delay": self.max_delay,
                "max_round_trip_delay": None if self.max_delay is None else 2 * self.max_delay,
                "bracket": [b if math.isfinite(b) else None for b in self.bracket],
                "evaluations": [{"T": T, "stable": ok, "why": why}
                                for T, ok, why in self.evaluations]}


def max_delay_time_domain(scenario, lo: float = 0.001, hi: float = 1.0, tol: float = 0.005,
                          progress: Callable[[str], None] | None = None) -> TimeDomainMaxDelay:
    """Bisect the largest one-way delay T (s, whole samples, T1 = T2 = T) with a stable
    :func:`bounded_run`, to ``tol`` s. Assumes the stable delays are an interval [lo, T*]
    (checked only at the bisection points)."""
    dt = scenario.dt
    a, b = max(1, round(lo / dt)), max(1, round(hi / dt))
    evals = []

    def ok(d: int) -> bool:
        stable, why = bounded_run(scenario, d)
        evals.append((d * dt, stable, why))
        if progress is not None:
            progress(f"T1 = T2 = {d * dt * 1e3:g} ms: {'stable' if stable else 'UNSTABLE'} ({why})")
        return stable
    if not ok(a):
        return TimeDomainMaxDelay(None, (0.0, a * dt), evals)
    if ok(b):
        return TimeDomainMaxDelay(b * dt, (b * dt, math.inf), evals)
    step = max(1, round(tol / dt))
    while b - a > step:
        mid = (a + b) // 2
        if ok(mid):
            a = mid
        else:
            b = mid
    return TimeDomainMaxDelay(a * dt, (a * dt, b * dt), evals)


# ---- teleop-stability on an n-joint scenario ------------------------------------------------
def report(scenario, *, max_delay: bool = False, points: int = 2000,
           progress: Callable[[str], None] | None = None) -> dict:
    """Everything above for one scenario: the coupling at q*, per-joint Llewellyn (derived
    where it decouples, the ideal form always), and with ``max_delay`` the time-domain
    bisection (where the loop does not decouple) or each joint's max delay (where it does)."""
    c = coupling(scenario)
    out: dict[str, Any] = {"operating_point": c.to_dict(), "controller": scenario.controller,
                           "T1": scenario.values["channel"]["T1"],
                           "T2": scenario.values["channel"]["T2"]}
    linear = scenario.controller in ("impedance", "smc")
    if linear:
        out["ideal_per_joint"] = per_joint_llewellyn(scenario, "ideal", points=points,
                                                     max_delay=max_delay)
    if c.decoupled and linear:
        out["criterion"] = "Llewellyn per joint (derived form)"
        out["derived_per_joint"] = per_joint_llewellyn(scenario, "derived", points=points,
                                                       max_delay=max_delay)
    else:
        out["criterion"] = ("the two-port criterion does not apply (the linearised loop "
                            "does not decouple per joint" + ("" if linear else
                            "; the controller is not the paper's linear family") + "); "
                            "time-domain max-delay bisection")
        if max_delay:
            out["time_domain_max_delay"] = max_delay_time_domain(
                scenario, progress=progress).to_dict()
    return out


def text(r: dict) -> list[str]:
    c = r["operating_point"]
    lines = [f"operating point q* = ({', '.join(f'{x:.4f}' for x in c['q_star'])}) rad "
             f"(slave; the held push on the wall), controller {r['controller']}, "
             f"T1 = {r['T1']:g} s, T2 = {r['T2']:g} s"]
    for side, s in c["sides"].items():
        lines.append(f"  {side}: |M_ij|/sqrt(M_ii M_jj) = {s['M_coupling']:.4g}, gravity "
                     f"stiffness coupling {s['G_coupling']:.4g}, model "
                     f"{'exact' if s['model_exact'] else 'scaled'}")
    lines.append(f"  decouples per joint: {'yes' if c['decoupled'] else 'no'} ({c['reason']})")
    lines.append(f"criterion: {r['criterion']}")
    for key, label in (("derived_per_joint", "derived"), ("ideal_per_joint", "ideal (F̂ = F)")):
        for row in r.get(key, []):
            md = row.get("max_round_trip_delay")
            verdict = ("ABSOLUTELY STABLE" if row["absolutely_stable"]
                       else "not absolutely stable")
            lines.append(f"  {label}, joint {row['joint']}: {verdict}"
                         f" (eta_min {row['eta_min']:.6g})"
                         + (f", max round trip {md:.4g} s" if md is not None else ""))
    td = r.get("time_domain_max_delay")
    if td is not None:
        T = td["max_one_way_delay"]
        hi = td["bracket"][1]
        lines.append("  time domain: " + ("unstable at the smallest delay" if T is None else
                     "stable (bounded, sustained contact without contact oscillation in "
                     f"the held window, at rest after release) up to T1 = T2 = "
                     f"{T * 1e3:g} ms" + (f", unstable at {hi * 1e3:g} ms" if hi else
                                         " (the largest delay tried)")
                     + f" ({len(td['evaluations'])} runs)"))
        for e in td["evaluations"]:
            lines.append(f"    T1 = T2 = {e['T'] * 1e3:g} ms: "
                         f"{'stable' if e['stable'] else 'UNSTABLE'} ({e['why']})")
    return lines
