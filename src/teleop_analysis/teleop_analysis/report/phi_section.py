"""REPORT.md's section on the sliding-mode boundary-layer sweep, and its criteria table."""
from __future__ import annotations

from .results import RunOutcome
from .tables import MD_PHI, markdown_table
from .text import ms
from .verdicts import (THRESHOLDS, check_contact, check_estimation, check_tracking,
                       describe_phis, phi_text)


def phi_criteria_table(phis: dict[float, RunOutcome], x_w: float) -> str:
    """Where in the boundary-layer sweep each criterion of the verdicts passes."""
    track_lim = THRESHOLDS["tracking"] * abs(x_w)
    rows = [("stable contact (claim 3): one onset, settles within "
             f"±{THRESHOLDS['settling_band']:.0%}", check_contact),
            (f"force estimation (claim 5): f_h and f_e errors ≤ "
             f"{THRESHOLDS['estimation']:.0%}", check_estimation),
            (f"free-motion tracking (claim 1): RMS ≤ {track_lim:.4g} rad",
             lambda r: check_tracking(r, track_lim))]
    lines = ["| criterion | passes at | fails at φ (rad/s) |", "|---|---|---|"]
    for text, fn in rows:
        passed = {p: fn(r).passed for p, r in sorted(phis.items()) if r.ok}
        judged = [p for p, ok in passed.items() if ok is not None]
        bad = [p for p in judged if not passed[p]]
        where = ("every swept φ" if judged and not bad else
                 describe_phis(passed) or "no swept φ")
        lines.append(f"| {text} | {where} | {', '.join(ms(p) for p in bad) or '–'} |")
    return "\n".join(lines)


def _sampled_limit(v: dict, phi_list: list[float]) -> str:
    fm, fs = v["master"]["sliding"], v["slave"]["sliding"]
    m_m, m_s, dt = v["master"]["plant"]["m"], v["slave"]["plant"]["m"], v["dt"]
    too_small = [x for x in phi_list           # the sampled sliding loop's limit, either side
                 if max(fs["k_g"] * dt / (x * m_s), fm["k_g"] * dt / (x * m_m)) >= 2]
    return ("The sampled loop of the sliding term needs K_g·dt/(φ·m) < 2 (m the true plant "
            f"mass); at the assumed φ it is {fs['k_g'] * dt / (fs['phi'] * m_s):.2g} on the "
            f"slave and {fm['k_g'] * dt / (fm['phi'] * m_m):.2g} on the master; "
            + ("every swept φ meets it." if not too_small else
               f"φ = {', '.join(ms(x) for x in too_small)} rad/s violate(s) it."))


def phi_section(doc) -> str:
    """The section on the boundary-layer sweep ('' without one)."""
    plan, phis = doc.plan, doc.runs.phis
    if not phis:
        return ""
    v = plan.base.values
    fm, fs = v["master"]["sliding"], v["slave"]["sliding"]
    phi_list = plan.phis or sorted(phis)
    reused = [p for p, r in phis.items() if r.spec.phi is None]
    gains = (f"K_g = {fm['k_g']:g} N·m" if fm["k_g"] == fs["k_g"] else
             f"K_g = {fm['k_g']:g} / {fs['k_g']:g} N·m master / slave")
    md = [
        "## Sensitivity: the sliding-mode boundary layer",
        "",
        f"The sliding gains are assumptions of `config/paper.yaml` ({gains}, "
        f"{phi_text(fm['phi'], fs['phi'])}" + (" on both sides" if fm["phi"] == fs["phi"]
                                                 else "")
        + "; the paper gives none, and φ is chosen so that the sliding-mode run holds the wall "
        "steadily, as the paper's figures show: README.md, \"Assumptions\"). This sweep "
        f"repeats the nominal case under the sliding-mode controller at {doc.default_label} "
        f"with the boundary layer φ_m = φ_s ∈ {{{', '.join(ms(p) for p in phi_list)}}} rad/s, "
        "everything else as in Table 2, each run through the same launcher into its own bag"
        + (f"; the φ = {ms(reused[0])} rad/s point is the Table 2 run" if reused else "")
        + ". Only the nominal case is swept: the off-nominal Table 2 cases are judged at the "
        "assumed φ only. Also in [phi_sweep.md](phi_sweep.md) and "
        "[phi_sweep.csv](phi_sweep.csv).",
        "",
        f"Inside its boundary layer the sliding term K_g·sat(s/φ) is the linear gain K_g/φ "
        f"(slave: {fs['k_g'] / fs['phi']:g} N·m·s/rad at the assumed φ, "
        f"{fs['k_g'] / min(phi_list):g} N·m·s/rad at φ = {ms(min(phi_list))} rad/s). "
        'docs/derivation.md §5 and docs/stability.md ("Sliding mode, inside the boundary '
        'layer") analyse how a large gain, the stiff wall and the force observer make the '
        "contact loop oscillate. " + _sampled_limit(v, phi_list),
        "",
        "Where each criterion of the verdicts passes in this sweep (the thresholds of the "
        "claims; the verdicts of claims 3 and 5 quote the first two rows):",
        "",
        phi_criteria_table(phis, plan.base.wall.x_w),
        "",
    ]
    if "phi_sweep" in doc.figures:
        from .text import CAPTIONS
        cap = CAPTIONS["phi_sweep"]
        md += [f"![{cap}]({doc.figures['phi_sweep']})", "", f"*{cap}*", ""]
    md += [markdown_table([phis[p] for p in sorted(phis)], MD_PHI), ""]
    return "\n".join(md) + "\n"
