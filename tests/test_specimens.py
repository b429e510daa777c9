"""Campaigns of several specimens (issue 28): the joint model against specimen-by-specimen
solves, the population estimator against its closed form, bad campaigns, and recovery and
coverage on the five-specimen FD data set."""

import dataclasses
import json
import math
import textwrap
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import run_runtime_bound

import spinejax as sj
from spinejax._fit.population import population_estimate

ROOT = Path(__file__).resolve().parents[1]
META = json.loads((ROOT / "data" / "specimens" / "truth.json").read_text())


def _series(name: str, n: int, pulse: str = "half-sine:30", gz: float = 10.0):
    """Specimen ``name``'s drop test of the shipped data set, its first ``n`` samples."""
    sp = next(s for s in META["specimens"] if s["name"] == name)
    s = sj.read_series(ROOT / "data" / "specimens" / f"{name}.csv", sp["sigma"], pulse, gz)
    return dataclasses.replace(
        s,
        id=f"{name}/{pulse}",
        specimen=name,
        times=s.times[:n],
        channels={c: v[:n] for c, v in s.channels.items()},
    )


def _mass(name: str) -> str:
    return next(s for s in META["specimens"] if s["name"] == name)["truth"]["M"]


def _three() -> sj.Problem:
    """Three specimens in two groups of data shapes: A and B one drop each (one group,
    vmapped), C a drop and a second, trapezoid pulse, and a wave-speed datum (a group of its
    own); E and lam_bar shared, Y0 per specimen, 8 axial / 4 bending modes, 21 samples."""
    specimens = tuple(sj.Specimen(n, {"M": _mass(n)}) for n in ("S1", "S2", "S3"))
    series = (
        _series("S1", 21),
        _series("S3", 21),
        _series("S2", 21),
        _series("S3", 21, "trapezoid:5,20,5", 8.0),
    )
    scalars = (sj.ScalarData("c", "wave_speed", "150 ft/s", "15 ft/s", specimen="S3"),)
    free = (
        sj.FreeParameter("E", "9000 psi"),
        sj.FreeParameter("Y0", "1.4 in", specimen="S3"),
        sj.FreeParameter("lam_bar", 0.4),
        sj.FreeParameter("Y0", "1.6 in", specimen="S1"),
        sj.FreeParameter("Y0", "1.5 in", specimen="S2"),
    )
    base = sj.Properties.paper_1970()
    opts = sj.SolveOptions(n_axial=8, n_bending=4)
    return sj.Problem(base, free, scalars, series, options=opts, specimens=specimens, name="three")


@pytest.fixture(scope="module")
def two_groups():
    return _three()


def _alone(problem: sj.Problem, name: str) -> tuple[sj.Problem, list[int]]:
    """Specimen ``name`` as a campaign of its own (its properties as series overrides, no
    specimens: the single-specimen code path), and the positions of its parameters."""
    sp = next(s for s in problem.specimens if s.name == name)
    idx = [i for i, f in enumerate(problem.free) if f.specimen in ("", name)]
    series = tuple(
        dataclasses.replace(s, specimen="", overrides={**sp.properties, **s.overrides})
        for s in problem.series
        if s.specimen == name
    )
    scalars = tuple(
        dataclasses.replace(d, specimen="") for d in problem.scalars if d.specimen == name
    )
    alone = sj.Problem(
        problem.base.replace(**sp.properties),
        tuple(dataclasses.replace(problem.free[i], specimen="") for i in idx),
        scalars,
        series,
        options=problem.options,
    )
    return alone, idx


@pytest.mark.verification  # four tangent-solve programs (~35 s of compiling)
def test_joint_model_is_each_specimen_alone(two_groups):
    # The joint residuals (the specimens grouped by the shape of their data, each group one
    # vmapped evaluation, the rows put back in the data vector's order) and their Jacobian
    # (formed per specimen over its shared and own columns by a custom JVP) against each
    # specimen fitted alone through the single-specimen path, its Jacobian by plain jacfwd,
    # scattered into the joint columns. A solve vmapped over its properties differs from the
    # same solve alone in its last digits (5e-11 of peak at a batch of one on this
    # configuration, measured: XLA's batched kernels round differently and the adaptive
    # steps follow), so the tolerance is 1e-9 of each block's scale; a wrong order, group or
    # column would be wrong by O(1).
    prob = two_groups
    res = prob.residuals()

    # jitted, so that the specimens alone of one shape (S1, S2) share one program: (J, m)
    def with_valid(r, y):
        pred, valid = r.predict(y)
        return pred, (pred, valid)

    jac = eqx.filter_jit(lambda r, z: jax.jacfwd(lambda y: with_valid(r, y), has_aux=True)(z))
    assert len(res.groups) == 2 and sorted(g.index.shape[0] for g in res.groups) == [1, 2]
    # off the starts, every column moved; S3's curvature (z[1]) raised past the theory's
    # initial slope (pi Y0 / L > 0.5 rad), so its rows are flagged outside it
    z = prob.z0() + 0.05 * jnp.arange(len(prob.free), dtype=float)
    z = z.at[1].add(0.7)
    J, (pred, valid) = jac(res, z)
    J, pred, valid = np.asarray(J), np.asarray(pred), np.asarray(valid)
    d, _ = prob.data_vector()
    ref, Jref, rows = np.zeros_like(d), np.zeros_like(J), 0
    vref = np.zeros(len(d), bool)
    order = []
    for d_ in prob.scalars:
        order.append(("scalar", d_.id, d_.specimen))
    for s in prob.series:
        order.append(("series", s.id, s.specimen))
    # each specimen's rows, in the data vector, in its own data vector's order
    starts, j = {}, 0
    for d_ in prob.scalars:
        starts[("scalar", d_.id)] = (j, 1)
        j += 1
    for s in prob.series:
        starts[("series", s.id)] = (j, len(s.times) * len(s.channels))
        j += len(s.times) * len(s.channels)
    for sp in prob.specimens:
        alone, idx = _alone(prob, sp.name)
        J1, (p1, v1) = jac(alone.residuals(), z[jnp.asarray(idx)])
        rows_of = [
            np.arange(*((a, a + n)))
            for kind, i, owner in order
            if owner == sp.name
            for a, n in [starts[(kind, i)]]
        ]
        r = np.concatenate(rows_of)
        ref[r] = p1
        vref[r] = v1
        Jref[np.ix_(r, idx)] = J1
        rows += len(r)
    assert rows == len(d)
    np.testing.assert_allclose(pred, ref, rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)))
    # the theory's validity flags in the data vector's order too (what valid_only reads)
    np.testing.assert_array_equal(valid, vref)
    assert 0 < int((~vref).sum()) < len(vref)
    print("outside the theory:", int((~vref).sum()), "of", len(vref))
    scale = np.max(np.abs(Jref), axis=0)
    np.testing.assert_allclose(J / scale, Jref / scale, rtol=0, atol=1e-8)
    # a specimen's rows do not move with another specimen's parameter: the block structure
    assert np.all(J[starts[("series", "S1/half-sine:30")][0], 1] == 0.0)
    # reverse mode through the custom JVP (Adam, NUTS): the gradient of chi^2 is 2 J_w^T r
    g = np.asarray(eqx.filter_jit(lambda r, zz: jax.grad(lambda y: jnp.sum(r(y) ** 2))(zz))(res, z))
    w = 1.0 / np.asarray(res.sigma)  # the whitened residuals' Jacobian is J / sigma
    r = (pred - np.asarray(res.data)) * w
    np.testing.assert_allclose(g, 2 * (J * w[:, None]).T @ r, rtol=1e-9)


def test_a_specimens_properties_are_its_own():
    # each specimen's properties at z: the campaign's base, its fixed M, the shared E and
    # lam_bar and its own Y0; asked without a specimen, the problem says it has several
    prob = _three()
    z = prob.z0()
    with pytest.raises(sj.CampaignError, match="several specimens"):
        prob.props(z)
    p = prob.props(z, specimen="S3")
    assert math.isclose(float(p.Y0), 1.4 * 0.0254, rel_tol=1e-12)
    assert math.isclose(float(p.E), 9000 * 6894.757293168361, rel_tol=1e-12)
    assert math.isclose(float(p.M), float(prob.specimens[2].properties["M"]), rel_tol=1e-15)
    assert math.isclose(float(prob.props(z, specimen="S1").Y0), 1.6 * 0.0254, rel_tol=1e-12)


def test_valid_only_drops_a_specimens_samples_past_the_theory():
    # fit(valid_only=True) on a specimen campaign: the series of the specimen whose record
    # leaves the theory at the estimate is fitted only before that time (t_max, its samples
    # kept at weight 0); the other specimens' series and the specimens themselves unchanged
    from types import SimpleNamespace

    from spinejax._fit.identify import within_theory

    prob = _three()
    s = prob.series[1]  # S3's drop
    t_out = float(s.times[15])
    res = SimpleNamespace(outside_theory={s.id: (6 * len(s.channels), t_out)})
    kept, dropped = within_theory(prob, res)  # type: ignore[arg-type]
    assert dropped == {s.id: 6 * len(s.channels)}
    assert [x.t_max for x in kept.series] == [None, t_out, None, None]
    assert kept.specimens == prob.specimens and kept.n_data == prob.n_data - dropped[s.id]
    assert [x.specimen for x in kept.series] == [x.specimen for x in prob.series]


def test_population_estimate_closed_forms():
    # Known variances zero: REML's tau is the sample sd of ln x, and the median's
    # Knapp-Hartung interval is Student's t interval on the sample mean, exactly.
    u = np.log(np.array([1.2, 1.5, 1.35, 1.7, 1.1]))
    m, (lo, hi), tau, (t_lo, t_hi) = population_estimate(u, np.zeros((5, 5)))
    sd = float(np.std(u, ddof=1))
    assert math.isclose(tau, sd, rel_tol=1e-6)
    assert math.isclose(m, float(np.mean(u)), rel_tol=1e-12)
    half = 2.7764451051977987 * sd / math.sqrt(5)  # t_{4, 0.975}
    assert math.isclose(hi - m, half, rel_tol=1e-6) and math.isclose(m - lo, half, rel_tol=1e-6)
    # ... and tau's Q-profile interval is the chi^2 interval of a normal sample's sd
    assert math.isclose(t_lo, sd * math.sqrt(4 / 11.143286781877796), rel_tol=1e-6)
    assert math.isclose(t_hi, sd * math.sqrt(4 / 0.48441855708793014), rel_tol=1e-6)


def test_population_intervals_cover_at_their_level():
    # 600 data sets of five specimens: ln x_s = m + tau N(0, 1) + s_s N(0, 1), the
    # estimation errors s_s unequal (lognormal about tau / 2). Each 95 % interval must cover
    # at least at its level, within 3 Monte Carlo standard errors (3 sqrt(.95 .05 / 600) =
    # 0.027): Q-profile is exact under the model, the floored Knapp-Hartung conservative.
    rng = np.random.default_rng(11)
    m0, tau0, n, N = 0.3, 0.25, 5, 600
    hit_m = hit_t = 0
    for _ in range(N):
        s = 0.5 * tau0 * np.exp(0.3 * rng.standard_normal(n))
        u = m0 + tau0 * rng.standard_normal(n) + s * rng.standard_normal(n)
        _, (lo, hi), _, (t_lo, t_hi) = population_estimate(u, np.diag(s**2))
        hit_m += lo <= m0 <= hi
        hit_t += t_lo <= tau0 <= t_hi
    tol = 3 * math.sqrt(0.95 * 0.05 / N)
    assert hit_m / N >= 0.95 - tol, hit_m / N
    assert abs(hit_t / N - 0.95) <= tol, hit_t / N


_HEAD = """
preset = "paper-1970"
[free.E]
start = "9000 psi"
"""


def _specimen(name: str, extra: str = "", series: bool = True) -> str:
    sp = next(s for s in META["specimens"] if s["name"] == "S1")
    sig = ", ".join(f'{k} = "{v}"' for k, v in sp["sigma"].items())
    out = f'\n[[specimen]]\nname = "{name}"\nproperties = {{ M = "{sp["truth"]["M"]}" }}\n'
    out += extra
    if series:
        out += (
            f'\n[[specimen.series]]\nfile = "{ROOT / "data" / "specimens" / "S1.csv"}"\n'
            f'pulse = "half-sine:30"\ngz = 10\nsigma = {{ {sig} }}\n'
        )
    return out


_Y0 = '\n[specimen.free.Y0]\nstart = "2 in"\n'
_POP = '\n[specimen.free.Y0]\nstart = "2 in"\npopulation = true\n'


@pytest.mark.parametrize(
    "body, match",
    [
        (_specimen("A", _Y0) + _specimen("B", _Y0, series=False), "specimen 'B' has no data"),
        (
            _specimen("A", _Y0) + _specimen("A", _Y0),
            "specimen name 'A' is used twice",
        ),
        (
            _specimen("A", '\n[specimen.free.E]\nstart = "8000 psi"\n'),
            r"free E\[A\]: E is free at both levels",
        ),
        (_specimen("A", _POP) + _specimen("B", _Y0), "population = true in some"),
        (_specimen("A", _POP) + _specimen("B"), "a population over one specimen"),
        (
            _specimen("A", _Y0)
            + '\n[[series]]\nfile = "x.csv"\npulse = "constant"\ngz = 1\nsigma = {a = "1 lbf"}\n',
            "beside \\[\\[specimen\\]\\] tables",
        ),
        (_specimen("A", '\n[specimen.free.Y0]\nstart = "2 in"\npopulation = 1\n'), "population"),
        (_specimen("A[1]", _Y0), "expected no"),
        (
            _specimen("A", _Y0) + "\n[free.lam_bar]\nstart = 0.4\npopulation = true\n",
            "a population is of per-specimen values",
        ),
        (_specimen("A", "colour = 3\n"), "unknown keys \\['colour'\\]"),
        (
            _specimen("A", _Y0).replace('M = "', 'M = "1 psi" }\n#'),
            "properties.M",
        ),
    ],
    ids=[
        "no-data",
        "name-twice",
        "both-levels",
        "population-partial",
        "population-of-one",
        "campaign-level-data",
        "population-not-bool",
        "bracket-in-name",
        "population-shared",
        "unknown-key",
        "wrong-unit",
    ],
)
def test_bad_specimen_campaigns_name_the_field(tmp_path, body, match):
    f = tmp_path / "c.toml"
    f.write_text(_HEAD + body)
    with pytest.raises(sj.CampaignError, match=match):
        sj.load_campaign(f)


_RECOVERY_SCRIPT = """
import json, sys
from pathlib import Path

import jax
import numpy as np

import spinejax as sj
from spinejax._fit.result import write_fit_mat
from spinejax._misc import jsonable

jax.config.update("jax_numpy_rank_promotion", "raise")
jax.config.update("jax_numpy_dtype_promotion", "strict")
root, out = Path(sys.argv[1]), Path(sys.argv[2])
# 8 axial / 4 bending modes: on the noise-free FD data every estimate is within 0.25
# standard errors of its truth
prob, _, _ = sj.load_campaign(root / "fit" / "specimens.toml")
prob = prob.replace(n_axial=8, n_bending=4)
meta = json.loads((root / "data" / "specimens" / "truth.json").read_text())
truth = {k: float(sj.Properties.paper_1970(**{k: v}).__getattribute__(k))
         for k, v in meta["shared"].items()}
vec = []
for sp in meta["specimens"]:
    truth[f"Y0[{sp['name']}]"] = float(sj.Properties.paper_1970(Y0=sp["truth"]["Y0"]).Y0)
    c = sj.read_series(
        root / "data" / "specimens" / f"{sp['name']}_clean.csv", sp["sigma"], meta["pulse"],
        meta["gz"],
    )
    s = next(x for x in prob.series if x.specimen == sp["name"])
    vec += [c.channels[ch] for ch in s.channels]
rec = sj.fit(prob, multistart=2, profile_points=5)
(out.parent / "result.json").write_text(json.dumps(jsonable(rec.to_json())))
write_fit_mat(out.parent / "result.mat", rec, rec.to_json())
cov = sj.coverage_study(
    prob, {k: np.float64(v) for k, v in truth.items()}, np.concatenate(vec), n_draws=60,
    seed=5, profile=False, chunk=2, max_steps=200,
)
out.write_text(json.dumps(dict(
    truth=truth, converged=bool(rec.converged), consistent=bool(rec.consistent),
    profile95=rec.profile95, verdict=rec.verdict, coverage=cov.to_json(),
)))
"""


@pytest.fixture(scope="module")
def five(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("five")
    (tmp / "run.py").write_text(_RECOVERY_SCRIPT)
    run_runtime_bound(str(tmp / "run.py"), str(ROOT), str(tmp / "out.json"))
    return json.loads((tmp / "out.json").read_text()), tmp / "result.json"


@pytest.mark.verification  # a joint fit with profiles and 60 refits of five specimens
def test_five_specimens_recover_the_truth_and_its_population(five):
    # Independent FD data (no inverse crime), 2 % noise: every shared and per-specimen
    # truth inside its 95 % profile interval, and the population's (the values were drawn
    # from lognormal(1.5 in, 0.25)) inside the population's intervals.
    out, result = five
    assert out["converged"] and out["consistent"]
    for k, t in out["truth"].items():
        lo, hi = out["profile95"][k]
        assert lo <= t <= hi, (k, lo, t, hi)
        assert out["verdict"][k] == "identifiable"
    doc = json.loads(result.read_text())
    assert sorted(doc["specimens"]) == ["S1", "S2", "S3", "S4", "S5"]
    assert doc["shared_parameters"] == ["E", "lam_bar"]
    pop = doc["populations"]["Y0"]
    lo, hi = pop["median_95"]
    assert lo <= 1.5 * 0.0254 <= hi, pop
    lo, hi = pop["log_sd_95"]
    assert lo <= META["population"]["Y0"]["log_sd"] <= hi, pop
    # the fitted population as a Monte Carlo distribution: its median and spread
    spec = sj.parse_spec(
        textwrap.dedent(
            f"""
            outputs = ["peak_base_force"]
            [model]
            duration = "20 ms"
            [forcing]
            pulse = "constant"
            gz = 10
            [properties]
            Y0 = {{dist = "population", fit = "{result.name}", low = "0.5 in", high = "2.5 in"}}
            """
        ),
        source=str(result.parent / "spec.toml"),
    )
    d = next(i.dist for i in spec.inputs if i.name == "Y0")
    assert d.kind == "lognormal" and d.support()[:2] == (0.5 * 0.0254, 2.5 * 0.0254)
    assert math.isclose(dict(d.params)["median"], pop["median"], rel_tol=1e-12)
    assert math.isclose(dict(d.params)["gsd"], pop["gsd"], rel_tol=1e-12)
    # result.mat: MATLAB names (a specimen's parameter Y0[S1] as Y0_S1)
    from scipy.io import loadmat

    mat = loadmat(result.parent / "result.mat")
    assert "profile_Y0_S1" in mat and "profile_E" in mat
    assert "parameters_Y0_S1_estimate" in mat["summary"].dtype.names


@pytest.mark.verification  # 60 refits of five specimens
def test_five_specimens_intervals_cover_over_noise_draws(five):
    # 60 noise draws on the noise-free FD data: the shared parameters' 95 % Wald intervals
    # cover their truth at 0.95 within 3 Monte Carlo standard errors (3 sqrt(.95 .05 / 60)
    # = 0.084), and so does each specimen's own.
    cov = five[0]["coverage"]
    print(json.dumps(cov, indent=1))
    assert cov["n_draws"] == 60 and cov["n_converged"] >= 57
    tol = 3 * math.sqrt(0.95 * 0.05 / cov["n_converged"])
    for k, rec in cov["parameters"].items():
        assert abs(rec["coverage"] - 0.95) <= tol, (k, rec["coverage"])


_DESIGN = """
preset = "paper-1970"
[model]
n_axial = 8
n_bending = 4
[free.E]
start = "8000 psi"
[design]
target_relative_se = 0.05

[[specimen]]
name = "A"
properties = { M = "0.05 lbf*s**2/in" }
[specimen.free.Y0]
start = "1.5 in"

[[specimen]]
name = "B"
properties = { M = "0.065 lbf*s**2/in", L = "17 in" }
[specimen.free.Y0]
start = "1.2 in"

[[candidate]]
id = "wave_speed_A"
kind = "scalar"
observable = "wave_speed"
sigma = "10 ft/s"
specimen = "A"

[[candidate]]
id = "deflection_A"
kind = "series"
channel = "midspan_deflection"
pulse = "half-sine:30"
gz = 10
window = ["0 ms", "20 ms"]
rate = "1 kHz"
sigma = "0.007 in"
specimen = "A"

[[candidate]]
id = "deflection_B"
kind = "series"
channel = "midspan_deflection"
pulse = "half-sine:30"
gz = 10
window = ["0 ms", "20 ms"]
rate = "1 kHz"
sigma = "0.007 in"
specimen = "B"
"""


@pytest.mark.verification  # two designs' tangent programs
def test_a_design_over_specimens_is_each_specimen_designed_alone(tmp_path):
    # spinejax design over two specimens (E shared, each Y0 its own): each candidate's
    # whitened Jacobian in ln x is that of the same candidate in a design of its specimen
    # alone (its M and L fixed, E and its Y0 free), scattered into the joint columns; a
    # specimen's candidates carry nothing about another's Y0 (exact zeros); and the
    # recommendation names what pins each specimen's own curvature.
    f = tmp_path / "d.toml"
    f.write_text(_DESIGN)
    design = sj.load_design(f)
    assert design.names == ["E", "Y0[A]", "Y0[B]"]
    _, jac = sj.candidate_jacobians(design)
    for name, cols in (("A", [0, 1]), ("B", [0, 2])):
        sp = next(s for s in design.specimens if s.name == name)
        alone = design.replace(
            base=design.base.replace(**sp.properties),
            free=tuple(dataclasses.replace(design.free[i], specimen="") for i in cols),
            candidates=tuple(
                dataclasses.replace(c, specimen="") for c in design.candidates if c.specimen == name
            ),
            specimens=(),
        )
        _, j1 = sj.candidate_jacobians(alone)
        other = [i for i in range(3) if i not in cols]
        for cid, J in j1.items():
            scale = np.max(np.abs(J))
            np.testing.assert_allclose(jac[cid][:, cols] / scale, J / scale, atol=1e-9)
            assert np.all(jac[cid][:, other] == 0.0), cid
    # without B's candidate the information has rank 2: nothing else sees Y0[B]
    J_a = np.concatenate([jac["wave_speed_A"], jac["deflection_A"]])
    assert np.linalg.matrix_rank(J_a.T @ J_a) == 2
    res = sj.design_experiment(design)
    assert all(math.isfinite(v) for v in res.full.relative_se.values())
    if res.recommended is not None:
        assert "deflection_B" in res.recommended.ids
