"""Frequentist coverage of the reported 95 % intervals over noise draws, in two modes.

'truth-start' refits every draw by Levenberg-Marquardt from the truth, in vmapped batches:
a check of the intervals alone (not of the global search), counting only the draws that
converge. 'as-fit' fits every draw exactly as ``fit`` (and ``spinejax fit``) would, from
the campaign's starts with its multistart and settings, and counts every draw: one that
does not converge, or gives no interval, is a miss. Its per-draw records can be kept in a
file and the study resumed from it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import CampaignError
from .._inputs.properties import PROPERTY_FIELDS
from .._misc import jsonable
from .._misc import progress as progress_bar
from .._units import user_value
from .identify import fit
from .optimise import solve_batch
from .problem import Problem
from .profiles import Z_95, locate_crossings
from .result import CoverageStudy, DrawFit, ParameterCoverage

MODES = ("truth-start", "as-fit")


def noise_draws(problem: Problem, clean: np.ndarray, n_draws: int, seed: int) -> np.ndarray:
    """(n_draws, n_rows) [SI]: ``clean`` (n_rows,) plus Gaussian noise of each datum's
    sigma; draw d from ``jax.random.fold_in(PRNGKey(seed), d)``, so a draw does not depend
    on how many are asked for (a study extended or resumed keeps its first draws)."""
    _, s = problem.data_vector()
    key = jax.random.PRNGKey(seed)
    z = [
        np.asarray(jax.random.normal(jax.random.fold_in(key, d), (s.size,))) for d in range(n_draws)
    ]
    return np.asarray(clean, float)[None, :] + np.reshape(z, (n_draws, s.size)) * s[None, :]


def coverage_study(
    problem: Problem,
    truth: dict[str, float],
    clean: np.ndarray,
    *,
    n_draws: int = 100,
    seed: int = 0,
    max_steps: int = 50,
    profile: bool = True,
    chunk: int = 10,
    fit_options: dict[str, Any] | None = None,
    record: str | Path | None = None,
    progress: bool = False,
) -> CoverageStudy:
    """Frequentist check of the reported 95 % intervals: add ``n_draws`` Gaussian noise draws
    (the problem's sigmas; ``noise_draws`` with ``seed``) to noise-free data ``clean`` [SI],
    shape (n_rows,), made at ``truth`` (name -> value by the unit rule: ``"5000 psi"`` or an
    array in SI; ideally made by an independent solver),
    refit each, and count how often each interval covers the truth.

    Without ``fit_options`` (mode 'truth-start'): LM started at the truth (at most
    ``max_steps``, ``chunk`` problems per compiled batch), the Gauss-Newton (Wald, in the
    unconstrained space) interval and with ``profile`` the profile-likelihood interval
    (each end located by ``locate_crossings``, as ``fit`` does), over the draws whose fit
    converged (only those are counted).

    With ``fit_options`` (mode 'as-fit'; the keyword arguments of ``fit``, e.g. a
    campaign's ``[fit]`` table as ``load_campaign`` returns it, its multistart, seed,
    max_steps, profile_points): each draw fitted by ``fit`` from the campaign's starts, and
    every draw counted: an unconverged fit or a missing interval end is a miss. ``record``
    (a file) keeps one JSON line per finished draw: a second call with the same problem,
    data, seed and options takes the draws already there and fits only the rest (a file
    of another study is refused). ``progress`` shows a bar on stderr.

    Returns a ``CoverageStudy``: per parameter the coverage of each interval, its Monte
    Carlo standard error sqrt(p (1 - p) / n), the mean estimate and the truth; the number
    converged; in 'as-fit' mode the ``DrawFit`` of every draw."""
    if isinstance(n_draws, bool) or not isinstance(n_draws, int) or n_draws < 1:
        raise CampaignError(f"n_draws: got {n_draws!r}, expected an integer >= 1")
    missing = [f.key for f in problem.free if f.key not in truth]
    if missing:
        raise CampaignError(f"truth: no value for the free parameters {missing}")
    # the unit rule: '5000 psi', a pint Quantity or an array in SI
    truth = {
        n: float(user_value(v, f"truth.{n}", PROPERTY_FIELDS[n][0])) if n in PROPERTY_FIELDS else v
        for n, v in truth.items()
    }
    _, s = problem.data_vector()
    clean = np.asarray(clean, float)
    if clean.shape != s.shape:
        raise CampaignError(f"clean: got shape {clean.shape}, expected {s.shape} (the data vector)")
    draws = noise_draws(problem, clean, n_draws, seed)
    if fit_options is None:
        if record is not None:
            raise CampaignError("record: only the 'as-fit' mode (fit_options given) keeps records")
        return _truth_start(
            problem, truth, draws, max_steps=max_steps, profile=profile, chunk=chunk
        )
    header = dict(
        study="coverage, as-fit",
        problem=problem.name,
        names=problem.names,
        seed=seed,
        fit_options=jsonable(dict(fit_options)),
        truth={n: float(v) for n, v in truth.items()},
        data=hashlib.sha256(np.concatenate([clean, s]).tobytes()).hexdigest(),
    )
    done = _read_record(Path(record), header) if record is not None else {}
    with progress_bar(
        n_draws, desc="coverage (as fit)", enabled=progress, initial=len(done), unit="fit"
    ) as bar:
        for d in range(n_draws):
            if d in done:
                continue
            t0 = time.perf_counter()
            res = fit(problem.with_data(draws[d]), **fit_options)
            done[d] = DrawFit.from_result(d, res, time.perf_counter() - t0)
            if record is not None:
                with open(record, "a") as fh:
                    fh.write(json.dumps(jsonable(dataclasses.asdict(done[d]))) + "\n")
            bar.update(1)
    fits = tuple(done[d] for d in range(n_draws))
    params = {}
    for f in problem.free:
        t = float(truth[f.key])
        cov = {}
        for kind in ("wald", "profile"):
            p = float(np.mean([r.covers(f.key, t, kind) for r in fits]))
            cov[kind] = (p, math.sqrt(p * (1 - p) / n_draws))
        profiled = fit_options.get("profile", True)
        params[f.key] = ParameterCoverage(
            coverage=cov["wald"][0],
            mc_standard_error=cov["wald"][1],
            mean_estimate=float(np.mean([r.estimate[f.key] for r in fits])),
            truth=t,
            profile_coverage=cov["profile"][0] if profiled else None,
            profile_mc_standard_error=cov["profile"][1] if profiled else None,
        )
    return CoverageStudy(
        n_draws=n_draws,
        n_converged=sum(r.converged for r in fits),
        parameters=params,
        mode="as-fit",
        draws=fits,
    )


def _read_record(path: Path, header: dict[str, Any]) -> dict[int, DrawFit]:
    """The draws already in the record ``path`` (made with ``header``), or a new record
    holding ``header``; a record of another study is refused, naming what differs."""
    if not path.exists() or path.stat().st_size == 0:
        path.write_text(json.dumps(header) + "\n")
        return {}
    lines = path.read_text().splitlines()
    try:
        head = json.loads(lines[0])
    except json.JSONDecodeError:
        raise CampaignError(f"record: {str(path)!r} is not a coverage record") from None
    differs = [k for k in header if head.get(k) != header[k]]
    if differs:
        raise CampaignError(
            f"record: {str(path)!r} holds another study (its {', '.join(differs)} "
            "differ); remove it or name another file"
        )
    out = {}
    for line in lines[1:]:
        try:
            d = DrawFit.from_json(json.loads(line))
        except (json.JSONDecodeError, TypeError, KeyError):
            continue  # a line cut short by an interrupted run: that draw is fitted again
        out[d.draw] = d
    return out


def _truth_start(
    problem: Problem,
    truth: dict[str, float],
    draws: np.ndarray,
    *,
    max_steps: int,
    profile: bool,
    chunk: int,
) -> CoverageStudy:
    """The 'truth-start' mode of ``coverage_study``: vmapped LM from the truth per draw."""
    n_draws = draws.shape[0]
    res = problem.residuals()
    k = len(problem.free)
    z_true = np.array([float(f.to_z(jnp.asarray(truth[f.key]))) for f in problem.free])
    fits = solve_batch(
        res, np.repeat(z_true[None], n_draws, 0), data=draws, chunk=chunk, max_steps=max_steps
    )
    ok = fits.ok.copy()
    se = np.full((n_draws, k), np.nan)
    for d in range(n_draws):
        F = fits.jacobian[d].T @ fits.jacobian[d]
        if ok[d] and np.all(np.isfinite(F)) and np.linalg.matrix_rank(F) == k:
            se[d] = np.sqrt(np.diag(np.linalg.inv(F)))
        else:
            ok[d] = False
    wald = np.abs(fits.z - z_true[None]) <= Z_95 * se
    covered = {"wald": wald}
    if profile:
        S = n_draws * 2 * k
        draw = np.repeat(np.arange(n_draws), 2 * k)
        held = np.tile(np.repeat(np.arange(k), 2), n_draws)
        sign = np.tile([-1.0, 1.0], n_draws * k)
        first = Z_95 * np.where(np.isfinite(se[draw, held]), se[draw, held], 0.1)
        cr = locate_crossings(
            res,
            fits.z[draw],
            held,
            sign,
            fits.chi2[draw],
            t_lo=np.zeros(S),
            q_lo=np.zeros(S),
            t_hi=np.full(S, np.inf),
            q_hi=np.full(S, np.nan),
            first=first,
            data=draws[draw],
            chunk=chunk,
            max_steps=max_steps,
        )
        t = np.where(cr.status == "closed", cr.t, np.inf).reshape(n_draws, k, 2)
        lo, hi = fits.z - t[..., 0], fits.z + t[..., 1]
        covered["profile"] = (lo <= z_true[None]) & (z_true[None] <= hi)
    n = int(ok.sum())
    params = {}
    for i, f in enumerate(problem.free):
        cov = {}
        for kind, c in covered.items():
            p = float(c[ok, i].mean()) if n else float("nan")
            cov[kind] = (p, math.sqrt(p * (1 - p) / n) if n else float("nan"))
        params[f.key] = ParameterCoverage(
            coverage=cov["wald"][0],
            mc_standard_error=cov["wald"][1],
            mean_estimate=float(np.mean([float(f.from_z(v)) for v in fits.z[ok, i]])),
            truth=float(truth[f.key]),
            profile_coverage=cov["profile"][0] if profile else None,
            profile_mc_standard_error=cov["profile"][1] if profile else None,
        )
    return CoverageStudy(n_draws=n_draws, n_converged=n, parameters=params)
