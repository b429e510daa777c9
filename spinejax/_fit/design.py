"""Experiment design: which candidate measurements identify the free parameters, and how well.

At the nominal point x0 (the free parameters' ``start`` values, the fixed properties) each
candidate measurement c (a scalar observable, or one time-history channel under a pulse
sampled over a window at a rate) with noise sigma_j on its datum j carries the Fisher
information, in the relative coordinates u_i = ln x_i,

    F_c = J_c^T J_c,    J_c[j, i] = (d m_j / d ln x_i) / sigma_j          (k, k)

with m_j the model's prediction of datum j (``Problem.predictions``: forward mode through
the solve, ``diffrax.ForwardMode``; every candidate's Jacobian in one pass). Independent
measurements add: a set S has F_S = sum_{c in S} F_c + F_prior, with F_prior =
diag((x_i / prior_sd_i)^2) for a parameter with a normal prior (its 1/sd^2 in ln x). The
linearised estimate of ln x has covariance F_S^-1, so the predicted relative standard error
of x_i is sqrt((F_S^-1)_ii) ~ SE(x_i) / x_i (a parameter fitted in logit space, one with
bounds, has the same SE to first order). Sets are ranked by D-optimality, log det F_S, and
by their worst predicted relative SE; a direction with eigenvalue below 1e-9 of the largest
is a null direction, and a parameter loading on one has an infinite SE (not identifiable).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import CampaignError
from .._inputs.properties import Properties
from .._misc import to_document
from .._observables import FIT_OPTIONS
from .._solve.options import SolveOptions
from .candidate import Candidate
from .problem import FreeParameter, Problem, ScalarData, SeriesData
from .specimens import Specimen

#: How the best set is searched: every subset ('exhaustive'), one candidate at a time
#: ('greedy'), or exhaustive up to ``EXHAUSTIVE_MAX`` candidates and greedy beyond ('auto').
SEARCHES = ("auto", "exhaustive", "greedy")
#: At most this many candidates are searched exhaustively (2^16 - 1 sets, a batched eigh).
EXHAUSTIVE_MAX = 16
#: A Fisher eigenvalue below this fraction of the largest is a null direction (the verdicts'
#: threshold, ``uncertainty.verdicts``); round-off leaves a true null near 1e-16.
NULL_RTOL = 1e-9


@dataclasses.dataclass(frozen=True)
class Design:
    """An experiment-design question: ``base`` (the fixed properties, SI) and ``free`` (the
    ``FreeParameter``s; their ``start`` is the nominal point, their prior, if any, adds
    information when ``use_priors``); ``candidates`` (at least one, ids unique);
    ``options`` the ``SolveOptions`` of the predictions (default ``FIT_OPTIONS``);
    ``target_relative_se`` (> 0) the relative SE every free parameter must reach;
    ``search`` one of ``SEARCHES``; ``name``; ``specimens``: a design over several
    specimens (each candidate's ``specimen`` names its own; free parameters shared or a
    specimen's, as in a campaign: ``Problem``), () for one."""

    base: Properties
    free: tuple[FreeParameter, ...]
    candidates: tuple[Candidate, ...]
    options: SolveOptions = FIT_OPTIONS
    target_relative_se: float = 0.05
    search: str = "auto"
    use_priors: bool = True
    name: str = "design"
    specimens: tuple[Specimen, ...] = ()

    def __post_init__(self):
        if not self.candidates:
            raise CampaignError("a design needs at least one candidate")
        ids = [c.id for c in self.candidates]
        if len(set(ids)) != len(ids):
            raise CampaignError(f"candidate ids repeated: {ids}")
        t = self.target_relative_se
        if (
            isinstance(t, bool)
            or not isinstance(t, int | float)
            or not (math.isfinite(t) and t > 0)
        ):
            raise CampaignError(f"target_relative_se: got {t!r}, expected a number > 0")
        if self.search not in SEARCHES:
            raise CampaignError(f"search: got {self.search!r}, expected one of {list(SEARCHES)}")

    def replace(self, **changes: Any) -> Design:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    @property
    def names(self) -> list[str]:
        """The free parameters' names, in order."""
        return [f.key for f in self.free]

    def problem(self) -> tuple[Problem, list[tuple[str, int]]]:
        """The candidates as one ``Problem`` (series under the same pulse and sampling share
        one solve) and the order of its data vector: (candidate id, rows) per block."""
        scalars = [c for c in self.candidates if c.kind == "scalar"]
        groups: list[tuple[tuple, list[Candidate]]] = []
        for c in self.candidates:
            if c.kind == "scalar":
                continue
            assert c.pulse is not None
            key = (type(c.pulse).__name__, c.pulse.describe(), float(c.pulse.amplitude))
            key += (c.window, c.rate, c.specimen)
            for k, members in groups:
                if k == key and all(m.channel != c.channel for m in members):
                    members.append(c)
                    break
            else:
                groups.append((key, [c]))
        series = []
        for _, members in groups:
            pulse = members[0].pulse
            assert pulse is not None
            series.append(
                SeriesData(
                    id="+".join(m.id for m in members),
                    pulse=pulse,
                    times=members[0].times,
                    channels={str(m.channel): np.zeros(m.n_data) for m in members},
                    sigmas={str(m.channel): np.float64(m.sigma) for m in members},
                    specimen=members[0].specimen,
                )
            )
        order = [(c.id, 1) for c in scalars]
        order += [(m.id, m.n_data) for _, members in groups for m in members]
        problem = Problem(
            base=self.base,
            free=self.free,
            scalars=tuple(
                dataclasses.replace(d, specimen=c.specimen)
                for c in scalars
                if isinstance(d := c.data(), ScalarData)
            ),
            series=tuple(series),
            options=self.options,
            name=self.name,
            specimens=self.specimens,
        )
        return problem, order


@dataclasses.dataclass(frozen=True)
class SetScore:
    """A set of candidates scored: ``ids``; ``n_data``; ``log_det`` = log det F_S (-inf
    when singular); ``rank`` of F_S; ``relative_se``: name -> predicted relative SE (inf
    for a parameter on a null direction); ``min_eigenvalue`` of F_S."""

    ids: tuple[str, ...]
    n_data: int
    log_det: float
    rank: int
    relative_se: dict[str, float]
    min_eigenvalue: float

    @property
    def worst(self) -> tuple[str, float]:
        """(name, relative SE) of the worst-determined parameter."""
        name = max(self.relative_se, key=lambda n: self.relative_se[n])
        return name, self.relative_se[name]

    def meets(self, target: float) -> bool:
        """Whether every free parameter's predicted relative SE is <= ``target``."""
        return all(v <= target for v in self.relative_se.values())

    def to_json(self) -> dict[str, Any]:
        return to_document(self, last={"worst": self.worst[0]})


@dataclasses.dataclass(frozen=True)
class DesignResult:
    """What ``design_experiment`` returns.

    ``design``; ``nominal``: name -> value [SI]; ``predictions``: id -> the model's
    predictions at the nominal point [SI], shape (n_c,); ``jacobians``: id -> J_c, shape
    (n_c, k), whitened and in ln x; ``fisher``: id -> F_c (k, k); ``prior_fisher`` (k, k);
    ``singles``: each candidate alone, in the candidates' order; ``ranking``: every set
    scored (exhaustive) or the greedy path, best D-optimality first; ``search``: how;
    ``full``: all candidates together; ``recommended``: the smallest set meeting the target
    (of those the largest log det), None when no set does; ``unidentifiable``: name -> why,
    for a parameter no combination identifies (a null direction of ``full``)."""

    design: Design
    nominal: dict[str, float]
    predictions: dict[str, np.ndarray]
    jacobians: dict[str, np.ndarray]
    fisher: dict[str, np.ndarray]
    prior_fisher: np.ndarray
    singles: tuple[SetScore, ...]
    ranking: tuple[SetScore, ...]
    search: str
    full: SetScore
    recommended: SetScore | None
    unidentifiable: dict[str, str]

    def score_set(self, ids: list[str] | tuple[str, ...]) -> SetScore:
        """The score of the candidate set ``ids`` (with the priors' information)."""
        known = [c.id for c in self.design.candidates]
        bad = [i for i in ids if i not in known]
        if bad:
            raise CampaignError(f"set: unknown candidates {bad}; expected ids among {known}")
        mask = np.array([[int(i in ids) for i in known]])
        fc = np.stack([self.fisher[i] for i in known])
        n_c = np.array([c.n_data for c in self.design.candidates])
        return _scores(self.design, mask, fc, self.prior_fisher, n_c)[0]

    def best_of_size(self) -> dict[int, SetScore]:
        """size -> the best-ranked set of that many candidates."""
        out: dict[int, SetScore] = {}
        for s in self.ranking:
            out.setdefault(len(s.ids), s)
        return dict(sorted(out.items()))

    def to_json(self, top: int = 50) -> dict[str, Any]:
        """design.json: the nominal point, the candidates and their F_c, the singles, the
        best set of each size, the first ``top`` of the ranking, the full set, the
        recommendation and the non-identifiable parameters."""
        d = self.design
        return dict(
            name=d.name,
            coordinates="u_i = ln x_i; relative SE = sqrt(diag(F^-1))",
            free=d.names,
            nominal={f.key: dict(si=self.nominal[f.key], shown=f.fmt(f.start)) for f in d.free},
            target_relative_se=d.target_relative_se,
            search=self.search,
            candidates=[
                dict(
                    id=c.id,
                    kind=c.kind,
                    what=c.describe(),
                    sigma=c.shown_sigma(),
                    sigma_si=c.sigma,
                    n_data=c.n_data,
                    fisher=self.fisher[c.id],
                )
                for c in d.candidates
            ],
            prior_fisher=self.prior_fisher,
            singles=[s.to_json() for s in self.singles],
            best_of_size={str(k): s.to_json() for k, s in self.best_of_size().items()},
            ranking=[s.to_json() for s in self.ranking[:top]],
            full=self.full.to_json(),
            recommended=None if self.recommended is None else self.recommended.to_json(),
            unidentifiable=self.unidentifiable,
        )


def _value_and_jacobian(fn, z: jax.Array) -> tuple[np.ndarray, np.ndarray]:
    """fn(z) (n,) and its Jacobian (n, k) by forward mode: one jvp per unit tangent, vmapped
    (what ``jax.jacfwd`` does, keeping the primal)."""
    k = z.shape[0]
    y, jt = jax.vmap(lambda t: jax.jvp(fn, (z,), (t,)))(jnp.eye(k, dtype=z.dtype))
    return np.asarray(y[0]), np.asarray(jt).T


def candidate_jacobians(design: Design) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Every candidate's predictions [SI] (id -> (n_c,)) and whitened Jacobian in ln x (id ->
    (n_c, k), J[j, i] = (d m_j / d ln x_i) / sigma_j) at the nominal point, in one forward-mode
    pass through ``Problem.predictions``."""
    problem, order = design.problem()
    z0 = problem.z0()
    y, jz = _value_and_jacobian(problem.predictions, z0)
    x = np.array([f.start for f in design.free])
    # dz/d ln x = x / (dx/dz): 1 for a log-space parameter
    ju = jz * (x / np.array([float(f.dx_dz(f.start)) for f in design.free]))[None, :]
    _, sigma = problem.data_vector()
    ju = ju / sigma[:, None]
    pos = {}
    off = 0
    for cid, n in order:
        pos[cid] = (off, off + n)
        off += n
    preds = {c.id: y[slice(*pos[c.id])] for c in design.candidates}
    jacs = {c.id: ju[slice(*pos[c.id])] for c in design.candidates}
    return preds, jacs


def prior_information(design: Design) -> np.ndarray:
    """diag((x_i / prior_sd_i)^2) in ln x, shape (k, k) (zero without priors or when the
    design does not use them)."""
    diag = [
        (f.start / f.prior_sd) ** 2 if design.use_priors and f.prior_sd is not None else 0.0
        for f in design.free
    ]
    return np.diag(diag)


def score(fishers: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Score a batch of Fisher matrices, shape (S, k, k): returns log det (S,) (-inf when
    singular), rank (S,), predicted relative SE (S, k) (inf for a parameter loading more
    than 1e-6 on a null direction: eigenvalue < ``NULL_RTOL`` of the largest) and the
    smallest eigenvalue (S,)."""
    lam, vec = np.linalg.eigh(fishers)
    k = lam.shape[-1]
    null = lam <= NULL_RTOL * np.maximum(lam[:, -1:], 1e-300)
    inv = np.where(null, 0.0, 1.0 / np.where(null, 1.0, lam))
    var = np.einsum("sij,sj->si", vec**2, inv)
    load = np.einsum("sij,sj->si", vec**2, null.astype(float))
    se = np.where(load > 1e-12, np.inf, np.sqrt(var))
    rank = k - null.sum(axis=1)
    logdet = np.where(rank == k, np.sum(np.log(np.where(null, 1.0, lam)), axis=1), -np.inf)
    return logdet, rank, se, lam[:, 0]


def _scores(design, masks, fc, prior, n_c) -> list[SetScore]:
    ids = [c.id for c in design.candidates]
    fs = np.einsum("sc,cij->sij", masks.astype(float), fc) + prior[None]
    logdet, rank, se, lmin = score(fs)
    return [
        SetScore(
            ids=tuple(ids[j] for j in np.flatnonzero(m)),
            n_data=int(m @ n_c),
            log_det=float(logdet[s]),
            rank=int(rank[s]),
            relative_se={n: float(se[s, i]) for i, n in enumerate(design.names)},
            min_eigenvalue=float(lmin[s]),
        )
        for s, m in enumerate(masks)
    ]


def _key(s: SetScore) -> tuple:
    """Ranking: full rank first, then D-optimality, then the worst relative SE."""
    return (-s.rank, -s.log_det, s.worst[1])


def design_experiment(design: Design) -> DesignResult:
    """Rank the candidates of ``design`` and recommend the smallest experiment.

    Computes every candidate's Jacobian once (``candidate_jacobians``), F_c = J_c^T J_c,
    and scores sets by summing them (plus the priors' information): every non-empty subset
    when ``search`` is 'exhaustive' (or 'auto' with at most ``EXHAUSTIVE_MAX``
    candidates), else greedily, adding at each step the candidate that best lowers the
    worst relative SE (full rank first). The recommendation is the set of fewest
    candidates whose every parameter has predicted relative SE <= the target (of those,
    the largest log det). A null direction of all candidates together names the
    parameters no combination identifies, with its eigenvalue. Returns a
    ``DesignResult``."""
    preds, jacs = candidate_jacobians(design)
    cands = design.candidates
    n = len(cands)
    fc = np.stack([jacs[c.id].T @ jacs[c.id] for c in cands])
    prior = prior_information(design)
    n_c = np.array([c.n_data for c in cands])
    eye = np.eye(n, dtype=int)
    singles = tuple(_scores(design, eye, fc, prior, n_c))
    full = _scores(design, np.ones((1, n), dtype=int), fc, prior, n_c)[0]
    target = design.target_relative_se
    exhaustive = design.search == "exhaustive" or (design.search == "auto" and n <= EXHAUSTIVE_MAX)
    if exhaustive:
        masks = (np.arange(1, 2**n)[:, None] >> np.arange(n)[None, :]) & 1
        ranking = sorted(_scores(design, masks, fc, prior, n_c), key=_key)
        ok = [s for s in ranking if s.meets(target)]
        small = min((len(s.ids) for s in ok), default=0)
        recommended = next((s for s in ok if len(s.ids) == small), None)
        how = f"exhaustive over all {2**n - 1} sets of {n} candidates"
    else:
        chosen = np.zeros(n, dtype=int)
        path: list[SetScore] = []
        while chosen.sum() < n and not (path and path[-1].meets(target)):
            trial = np.array([chosen + eye[j] for j in range(n) if not chosen[j]])
            scored = _scores(design, trial, fc, prior, n_c)
            best = min(range(len(scored)), key=lambda i: (-scored[i].rank, scored[i].worst[1]))
            # (full rank first, then the worst relative SE)
            chosen = trial[best]
            path.append(scored[best])
        ranking = sorted(path, key=_key)
        recommended = next((s for s in path if s.meets(target)), None)
        how = f"greedy over {n} candidates, {len(path)} steps"
    if prior.any():  # the priors alone may already suffice: the empty experiment
        none = _scores(design, np.zeros((1, n), dtype=int), fc, prior, n_c)[0]
        recommended = none if none.meets(target) else recommended
    return DesignResult(
        design=design,
        nominal={f.key: f.start for f in design.free},
        predictions=preds,
        jacobians=jacs,
        fisher={c.id: fc[i] for i, c in enumerate(cands)},
        prior_fisher=prior,
        singles=singles,
        ranking=tuple(ranking),
        search=how,
        full=full,
        recommended=recommended,
        unidentifiable=_null_evidence(design, fc.sum(axis=0) + prior),
    )


def _null_directions(design: Design, f: np.ndarray) -> list[tuple[str, dict[str, float]]]:
    """The null directions of ``f`` (k, k): per direction its text (the eigenvalue and the
    combination of ln x along it) and the loadings (> 1e-6) by parameter name."""
    lam, vec = np.linalg.eigh(f)
    lam_max = max(float(lam[-1]), 1e-300)
    out = []
    for j in np.flatnonzero(lam <= NULL_RTOL * lam_max):
        v = vec[:, j] * np.sign(vec[np.argmax(np.abs(vec[:, j])), j])
        terms = [(v[i], n) for i, n in enumerate(design.names) if abs(v[i]) > 1e-3]
        along = f"{terms[0][0]:.3g} ln {terms[0][1]}" + "".join(
            f" {'-' if c < 0 else '+'} {abs(c):.3g} ln {n}" for c, n in terms[1:]
        )
        text = (
            f"Fisher eigenvalue {lam[j]:.2g} (0 to round-off; largest {lam_max:.3g}) along {along}"
        )
        loads = {n: float(abs(v[i])) for i, n in enumerate(design.names) if abs(v[i]) > 1e-6}
        out.append((text, loads))
    return out


def _null_evidence(design: Design, f: np.ndarray) -> dict[str, str]:
    """name -> why no set identifies it: the null direction of ``f`` (all candidates) it
    loads on."""
    out: dict[str, str] = {}
    for text, loads in _null_directions(design, f):
        for n, w in loads.items():
            out.setdefault(
                n, f"all candidates together leave a null direction: {text}; loading {w:.3g}"
            )
    return out
