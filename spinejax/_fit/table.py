"""The fit's table, as `spinejax fit` prints it: ``format_fit``."""

from __future__ import annotations

from .result import FitResult


def format_fit(res: FitResult) -> str:
    """The table ``spinejax fit`` prints, as text: the warnings first (a rejected model,
    observations the model cannot reproduce, data outside the theory), then the estimates,
    standard errors, 95 % intervals (profile, or Wald when profiles were skipped) and
    verdicts in the campaign's units, the evidence of every verdict but 'identifiable', and
    the chi^2 test with the convergence sentence."""
    lines = [f"WARNING: {w}" for w in res.warnings]
    profiled = any(p.profile.values for p in res.parameters.values())
    kind = "profile" if profiled else "Wald"
    mark = " *" if res.model_rejected else ""
    w = max([10, *(len(n) for n in res.parameters)])  # 'material.beta' is 13
    lines.append(
        f"{'parameter':<{w}} {'unit':<6} {'estimate':>11} {'std err':>10} "
        f"{'95 % ' + kind + mark:>24}  verdict"
    )
    notes = []
    specimen = {f.key: f.specimen for f in res.problem.free}
    fixed = {sp.name: sp for sp in res.problem.specimens}
    heading = None
    for n, p in res.parameters.items():
        sp = specimen.get(n, "")
        if res.problem.specimens and sp != heading:
            heading = sp
            if not sp:
                lines.append("shared:")
            else:
                props = ", ".join(f"{k} = {fixed[sp].shown(k)}" for k in fixed[sp].properties)
                lines.append(f"specimen {sp}" + (f" (fixed: {props}):" if props else ":"))
        v = p.in_shown_unit()
        lo, hi = v["profile_95"] if profiled else v["wald_95"]
        if v["standard_error"] is None:
            iv = "none"
        else:
            iv = f"[{'open' if lo is None else f'{lo:.4g}'}, " + (
                f"{'open' if hi is None else f'{hi:.4g}'}]"
            )
        se = "-" if v["standard_error"] is None else format(v["standard_error"], ".3g")
        lines.append(
            f"{n:<{w}} {v['unit']:<6} {v['estimate']:>11.5g} {se:>10} {iv:>24}  {p.verdict.label}"
        )
        if p.verdict.label != "identifiable":
            notes.append(f"  {n}: {p.verdict.evidence}")
    lines += notes
    for name, pop in res.populations.items():
        label, f = pop.shown
        m_lo, m_hi = pop.median_95
        t_lo, t_hi = pop.log_sd_95
        lines.append(
            f"population of {name} over {len(pop.specimens)} specimens (lognormal): median "
            f"{pop.median * f:.4g} {label} [{m_lo * f:.4g}, {m_hi * f:.4g}], log-sd "
            f"{pop.log_sd:.3g} [{t_lo:.3g}, {t_hi:.3g}] (geometric sd {pop.gsd:.3g})"
        )
        lines.append(f"  as a Monte Carlo spec's entry: {pop.mc_entry()}")
    if mark:
        lines.append("  * conditional on a model the chi2 test rejects")
    pv = "n/a (dof <= 0)" if res.p_value is None else f"{res.p_value:.3g}"
    lines.append(
        f"chi2 = {res.chi2_data:.4g}, dof = {res.dof}, p = {pv}, converged = {res.converged}"
    )
    lines.append(f"convergence: {res.convergence}")
    return "\n".join(lines)
