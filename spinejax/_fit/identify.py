"""``fit``: the multistart optimisation, then the uncertainty, into a ``FitResult``."""

from __future__ import annotations

import numpy as np

from .._errors import OptionError
from .._misc import progress as progress_bar
from .optimise import multistart as run_multistart
from .problem import Problem
from .result import FitResult, ParameterFit, Profile, si_unit
from .uncertainty import curvature, goodness_of_fit, profile_grids, profile_interval, verdicts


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
) -> FitResult:
    """Fit ``problem`` and say how well its parameters are determined.

    The optimisation is vmapped multistart Levenberg-Marquardt (``method='lm'``, at most
    ``max_steps`` steps per start) or optax Adam on chi^2 (``method='adam'``, ``max_steps``
    iterations at ``learning_rate`` in the unconstrained space), from ``multistart`` starts
    (the campaign's, then draws with ``seed``). Then the Gauss-Newton covariance, the
    profile likelihoods on ``profile_points`` points per parameter (``profile=False`` skips
    them), a verdict per parameter and the chi^2 test. ``progress`` shows a bar on stderr.

    Returns a ``FitResult`` (estimates in SI, standard errors, Wald and profile 95 %
    intervals, verdicts, correlations, chi^2 and its p-value, a converged flag)."""
    if profile and not (isinstance(profile_points, int) and profile_points >= 2):
        raise OptionError(f"profile_points: got {profile_points!r}, expected an integer >= 2")
    if not (isinstance(max_steps, int) and max_steps >= 1):
        raise OptionError(f"max_steps: got {max_steps!r}, expected an integer >= 1")
    rfn = problem.residual_fn()
    k = len(problem.free)
    k_free = len(problem.free)
    with progress_bar(
        2 + int(profile), desc=f"fit: {multistart} starts", enabled=progress, unit="stage"
    ) as bar:
        # each stage is one compiled, vmapped batch: progress is per stage, not per start
        best = run_multistart(
            problem,
            rfn,
            n=multistart,
            seed=seed,
            max_steps=max_steps,
            method=method,
            learning_rate=learning_rate,
        )
        bar.update(1)
        bar.set_description("fit: curvature")
        z = best.z
        curv = curvature(rfn, z)
        converged = best.converged and curv.stationary()
        bar.update(1)

        if profile:
            bar.set_description(f"fit: profiles ({k_free} x {profile_points} points)")
            grids, dchi = profile_grids(rfn, z, curv.se_z, best.chi2, profile_points, max_steps)
            bar.update(1)
            profiles = {
                f.name: profile_interval(f, grids[i], dchi[i], float(z[i]))
                for i, f in enumerate(problem.free)
            }
        else:
            profiles = {f.name: Profile() for f in problem.free}

    verdict = verdicts(problem, curv, profiles, profile)
    se_z = curv.se_z
    parameters = {}
    for i, f in enumerate(problem.free):
        x = float(f.from_z(z[i]))
        parameters[f.name] = ParameterFit(
            name=f.name,
            estimate=x,
            unit=si_unit(f.name),
            standard_error=float(se_z[i] * f.dx_dz(x)),
            wald_95=(
                float(f.from_z(z[i] - 1.96 * se_z[i])),
                float(f.from_z(z[i] + 1.96 * se_z[i])),
            ),
            profile=profiles[f.name],
            verdict=verdict[f.name],
            shown=f.shown(),
        )

    r = np.asarray(rfn(z))
    n_data = problem.n_data
    chi2_data = float(np.sum(r[:n_data] ** 2))
    dof, p_value, consistent = goodness_of_fit(chi2_data, n_data, k)
    dvec, svec = problem.data_vector()
    return FitResult(
        problem=problem,
        z=np.asarray(z),
        parameters=parameters,
        correlation=curv.correlation,
        chi2=best.chi2,
        chi2_data=chi2_data,
        dof=dof,
        p_value=p_value,
        consistent=consistent,
        converged=converged,
        starts=best.starts,
        fisher_eigenvalues=curv.eigenvalues,
        predictions=np.asarray(problem.predictions(z)),
        data=dvec,
        sigma=svec,
    )
