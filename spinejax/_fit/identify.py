"""``fit``: the multistart optimisation, then the uncertainty, into a ``FitResult``."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .._errors import OptionError
from .._misc import progress as progress_bar
from .._observables import OBSERVABLES
from .._units import shown_unit
from .optimise import multistart as run_multistart
from .population import fit_population
from .problem import Problem
from .profiles import ProfileScan, profile_scan
from .result import NO_INTERVAL, FitResult, ParameterFit, Profile, si_unit
from .uncertainty import (
    MISFIT_P,
    Curvature,
    GroupMisfit,
    convergence,
    curvature,
    goodness_of_fit,
    group_misfit,
    profile_of,
    verdicts,
)

#: What a fit that reads a resonance with the default observable is told when it cannot
#: follow it (a jump, or no convergence): issue 25, item 6.
AXIAL_FREQUENCY_HINT = (
    "{ids} read as axial_frequency: the coupled linear mode with the largest effective "
    "mass, which jumps from one mode to another as the parameters change, so a fit cannot "
    "follow it where two modes share the effective mass; to read a measured resonance as "
    "the straight rod's first axial mode (smooth in every parameter; what most literature "
    'values assume), add observable_map = {{ axial_frequency = "axial_frequency_rod" }} to '
    "[scalars]"
)


def fit(
    problem: Problem,
    *,
    multistart: int = 8,
    seed: int = 0,
    max_steps: int = 200,
    profile_points: int = 21,
    profile: bool = True,
    progress: bool = False,
    method: str = "lm",
    learning_rate: float = 0.05,
    valid_only: bool = False,
) -> FitResult:
    """Fit ``problem`` and say how well its parameters are determined.

    The optimisation is vmapped multistart Levenberg-Marquardt (``method='lm'``, at most
    ``max_steps`` steps per start) or optax Adam on chi^2 (``method='adam'``, ``max_steps``
    iterations at ``learning_rate`` in the unconstrained space), from ``multistart`` starts
    (the campaign's, then draws with ``seed``). Then the Gauss-Newton covariance, the
    profile likelihoods on ``profile_points`` points per parameter with each 95 % interval
    end located to a tolerance (``profile=False`` skips them), a verdict per parameter and
    the chi^2 test. Every batch of fits (starts, profile points, interval ends) runs
    ``multistart`` problems at a time through one compiled program, so a second fit of a
    campaign of the same shape compiles nothing (``fit_compile_count``).

    Validity: the series points outside the moderate-rotation theory at the estimate are
    counted (``FitResult.outside_theory``) and warned about; ``valid_only`` drops them and
    fits again from the estimate. ``progress`` shows a bar on stderr.

    Returns a ``FitResult`` (estimates in SI, standard errors, Wald and profile 95 %
    intervals, verdicts, correlations, chi^2 and its p-value, a converged flag, warnings
    in words)."""
    if profile and not (isinstance(profile_points, int) and profile_points >= 2):
        raise OptionError(f"profile_points: got {profile_points!r}, expected an integer >= 2")
    if not (isinstance(max_steps, int) and max_steps >= 1):
        raise OptionError(f"max_steps: got {max_steps!r}, expected an integer >= 1")
    if not isinstance(valid_only, bool):
        raise OptionError(f"valid_only: got {valid_only!r}, expected True or False")
    kw: dict[str, Any] = dict(
        multistart=multistart,
        seed=seed,
        max_steps=max_steps,
        profile_points=profile_points,
        profile=profile,
        progress=progress,
        method=method,
        learning_rate=learning_rate,
    )
    res = _fit(problem, **kw)
    if valid_only and any(n for n, _ in res.outside_theory.values()):
        kept, dropped = within_theory(problem, res)
        start = kept.replace(
            free=tuple(
                dataclasses.replace(f, start=np.float64(res.estimate[f.key])) for f in kept.free
            )
        )
        res = dataclasses.replace(_fit(start, **kw), dropped=dropped)
    return res


def within_theory(problem: Problem, res: FitResult) -> tuple[Problem, dict[str, int]]:
    """``problem`` with every series fitted only before its first time outside the theory
    at the estimate of ``res`` (``SeriesData.t_max``: the samples stay, with weight 0, so
    the compiled fit is reused); and series id -> data points dropped."""
    series, dropped = [], {}
    for s in problem.series:
        _, t_bad = res.outside_theory.get(s.id, (0, None))
        if t_bad is None:
            series.append(s)
            continue
        keep = np.asarray(s.times) < t_bad
        if keep.sum() < 1:
            raise OptionError(
                f"valid_only: series {s.id!r} is outside the theory from its first sample "
                f"({t_bad * 1e3:.4g} ms): nothing of it is within the theory"
            )
        dropped[s.id] = int((~keep).sum()) * len(s.channels)
        series.append(dataclasses.replace(s, t_max=np.float64(t_bad)))
    return problem.replace(series=tuple(series)), dropped


def _outside_theory(problem: Problem, valid: np.ndarray) -> dict[str, tuple[int, float | None]]:
    """series id -> (fitted data points outside the moderate-rotation theory, the first
    such time [s]) from the best fit's validity flags ``valid`` (n_rows,)."""
    out = {}
    j = len(problem.scalars)
    for s in problem.series:
        n = len(s.times)
        bad = ~np.asarray(valid[j : j + n], bool) & s.used  # the same flags for every channel
        t_bad = float(np.asarray(s.times)[bad][0]) if bad.any() else None
        out[s.id] = (int(bad.sum()) * len(s.channels), t_bad)
        j += n * len(s.channels)
    return out


def _p_text(t: GroupMisfit) -> str:
    """The p-value of a ``GroupMisfit`` in words."""
    if t.dof == 0:
        return "an exactly determined fit must match it: it has no residual freedom"
    return "p < 1e-300" if t.p < 1e-300 else f"p = {t.p:.2g}"


def _misfits(
    problem: Problem,
    pred: np.ndarray,
    data: np.ndarray,
    curv: Curvature,
    r: np.ndarray,
    J: np.ndarray,
) -> tuple[list[str], list[tuple[GroupMisfit, str, str]]]:
    """Sentences for the warnings of a rejected or unconverged fit, from the best fit's
    predictions ``pred`` and the ``data`` [SI] (n_rows,), its ``curv``ature and whitened
    residuals ``r`` (m,) with their Jacobian ``J`` (m, k): each observation and
    each series channel whose chi^2 at the best fit is improbable under the noise model
    (``group_misfit``: p < ``MISFIT_P``) is "not reproduced", worst first, in the data
    file's units, with its p-value; when the model is rejected and no single one is, the
    one of smallest p is named as the largest misfit. Returns (the sentences, every
    group's (test, what, how) by increasing p)."""
    _, sigma = problem.data_vector()
    found = []
    for j, d in enumerate(problem.scalars):
        t = group_misfit(r, J, curv.covariance, np.array([j]))
        kind = OBSERVABLES[d.observable][0]
        label, f = shown_unit(kind, f"1 {d.unit}" if d.unit else None)
        found.append(
            (
                t,
                f"observation {d.id} ({d.observable})",
                f"measured {data[j] * f:.4g} +- {sigma[j] * f:.3g} {label}, the closest the "
                f"model comes is {pred[j] * f:.4g} {label} "
                f"({(pred[j] - data[j]) / sigma[j]:+.1f} sigma)",
            )
        )
    j = len(problem.scalars)
    for s in problem.series:
        n = len(s.times)
        for ch in s.channels:
            rows = j + np.flatnonzero(s.used)
            t = group_misfit(r, J, curv.covariance, rows)
            rms = float(np.sqrt(t.chi2 / max(t.n, 1)))
            found.append(
                (
                    t,
                    f"series {s.id}, {ch}",
                    f"chi2 = {t.chi2:.4g} on {t.n} points (rms misfit {rms:.2f} sigma), "
                    f"expected {t.scale * t.dof:.4g} +- {t.scale * np.sqrt(2 * t.dof):.2g}",
                )
            )
            j += n
    found.sort(key=lambda x: x[0].p)
    out = [
        f"{what} is not reproduced ({_p_text(t)}): {how}"
        for t, what, how in found
        if t.p < MISFIT_P
    ]
    return out, found


def _fit(
    problem: Problem,
    *,
    multistart: int,
    seed: int,
    max_steps: int,
    profile_points: int,
    profile: bool,
    progress: bool,
    method: str,
    learning_rate: float,
) -> FitResult:
    res = problem.residuals()
    k = len(problem.free)
    chunk = multistart
    with progress_bar(
        2 + int(profile), desc=f"fit: {multistart} starts", enabled=progress, unit="stage"
    ) as bar:
        # each stage is one or more compiled, vmapped batches: progress is per stage
        best, batch = run_multistart(
            problem,
            res,
            n=multistart,
            seed=seed,
            max_steps=max_steps,
            method=method,
            learning_rate=learning_rate,
            chunk=chunk,
        )
        bar.update(1)
        bar.set_description("fit: curvature")
        z = np.asarray(best.z)
        z_start = np.asarray(best.start)
        curv = curvature(batch.jacobian[best.index], batch.residuals[best.index])
        converged, why = convergence(problem, best, curv, max_steps=max_steps, method=method)
        bar.update(1)

        scan: ProfileScan | None = None
        if profile:
            bar.set_description(f"fit: profiles ({k} x {profile_points} points)")
            scan = profile_scan(
                res,
                z,
                curv.se_z,
                best.chi2,
                n=profile_points,
                chunk=chunk,
                max_steps=max_steps,
            )
            bar.update(1)
    profiles = {
        f.key: (profile_of(f, scan, i) if scan is not None else Profile())
        for i, f in enumerate(problem.free)
    }
    verdict = verdicts(
        problem, curv, profiles, profile, z=z, z_start=z_start, converged=converged, why=why
    )

    r = batch.residuals[best.index]
    dvec, svec = problem.data_vector()
    n_rows, n_data = len(dvec), problem.n_data
    chi2_data = float(np.sum(r[:n_rows] ** 2))
    dof, p_value, consistent = goodness_of_fit(chi2_data, n_data, k)
    rejected = consistent is False
    se_z = curv.se_z
    parameters = {}
    for i, f in enumerate(problem.free):
        x = float(f.from_z(z[i]))
        v = verdict[f.key]
        hide = v.label in NO_INTERVAL
        prof = profiles[f.key]
        if hide:
            prof = dataclasses.replace(prof, lower=None, upper=None)
        parameters[f.key] = ParameterFit(
            name=f.key,
            estimate=x,
            unit=si_unit(f.name),
            standard_error=None if hide else float(se_z[i] * f.dx_dz(x)),
            wald_95=(None, None)
            if hide
            else (
                float(f.from_z(z[i] - 1.96 * se_z[i])),
                float(f.from_z(z[i] + 1.96 * se_z[i])),
            ),
            profile=prof,
            verdict=v,
            shown=f.shown(),
            conditional=rejected,
        )

    populations = {}
    for name in dict.fromkeys(f.name for f in problem.free if f.population):
        idx = [i for i, f in enumerate(problem.free) if f.population and f.name == name]
        fs = [problem.free[i] for i in idx]
        x = np.array([float(f.from_z(z[i])) for f, i in zip(fs, idx, strict=True)])
        populations[name] = fit_population(
            name,
            tuple(f.specimen for f in fs),
            x,
            curv.covariance[np.ix_(idx, idx)],
            np.array([float(f.dx_dz(v)) for f, v in zip(fs, x, strict=True)]),
            shown=fs[0].shown(),
        )

    pred = batch.predictions[best.index]
    outside = _outside_theory(problem, batch.valid[best.index])
    warnings = []
    if rejected:
        pv = (
            "an exactly determined problem it cannot match"
            if p_value is None
            else (f"p = {p_value:.2g}")
        )
        warnings.append(
            f"the model is rejected: chi2 = {chi2_data:.4g} on {dof} degrees of freedom "
            f"({pv}); every interval below is conditional on a model the data reject"
        )
    if not converged:
        warnings.append(f"the fit did not converge: {why}")
    if rejected or not converged:
        named, found = _misfits(
            problem, pred, dvec, curv, batch.residuals[best.index], batch.jacobian[best.index]
        )
        if rejected and not named and found:
            t, what, how = found[0]
            named = [
                f"the largest misfit is {what} ({_p_text(t)}): {how}; no single observation "
                f"is improbable at p < {MISFIT_P:g}"
            ]
        warnings += named
    axial = [d.id for d in problem.scalars if d.observable == "axial_frequency"]
    jumped = any("not smooth" in p.profile.note for p in parameters.values())
    if axial and (jumped or not converged):
        warnings.append(AXIAL_FREQUENCY_HINT.format(ids=", ".join(axial)))
    for sid, (n, t) in outside.items():
        if n:
            assert t is not None
            warnings.append(
                f"series {sid}: {n} data points (from {t * 1e3:.4g} ms on) lie outside the "
                "moderate-rotation theory at the estimate; valid_only = true drops them"
            )
    return FitResult(
        problem=problem,
        z=z,
        parameters=parameters,
        correlation=curv.correlation,
        chi2=best.chi2,
        chi2_data=chi2_data,
        dof=dof,
        p_value=p_value,
        consistent=consistent,
        converged=converged,
        convergence=why,
        decrement=best.decrement,
        starts=best.starts,
        fisher_eigenvalues=curv.eigenvalues,
        predictions=pred,
        data=dvec,
        sigma=svec,
        warnings=tuple(warnings),
        outside_theory=outside,
        populations=populations,
    )
