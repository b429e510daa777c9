"""Experiment design: the Fisher information against finite differences, the predicted SEs
against the spread of refits of simulated noisy experiments, the recommendation on cases
with known answers, and ``spinejax design`` end to end."""

import dataclasses
import functools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers import finite_difference_jvp

import spinejax as sj
from spinejax._cli import main

# one xdist worker runs this file: the example's compiled solve is shared by every test
pytestmark = pytest.mark.xdist_group("design")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "fit" / "design_wave_resonance.toml"
FT = 0.3048
PSI = 6894.757293168361


@functools.cache
def _example():
    design = sj.load_design(EXAMPLE)
    return design, sj.design_experiment(design)


# built once per process (--dist loadfile keeps this file on one worker)
@pytest.fixture(scope="session")
def example():
    """The shipped example and its result (the one compile of the time-history solve: every
    later design with the same pulse and sampling reuses it)."""
    return _example()


def test_fisher_matches_finite_differences(example):
    # The Jacobian of the whitened predictions in ln x, and F = J^T J, against central
    # differences of the same predictions (x_i -> x_i exp(+-eps), eps = sqrt(eps_mach) 100 =
    # 1.5e-6, the step of the gradient tests) for a scalar and two channels of one solve.
    # rtol 1e-12 makes the solve smooth in the parameters to ~1e-12, so the differences are
    # accurate to ~1e-12 / 1.5e-6 ~ 1e-6 of the largest entry; 1e-5 leaves a margin of 10.
    design, _ = example
    keep = ("resonance", "deflection_10g", "base_force_10g")
    d = design.replace(
        candidates=tuple(c for c in design.candidates if c.id in keep),
        options=design.options.replace(rtol=1e-12, atol=1e-14),
    )
    _, jac = sj.candidate_jacobians(d)
    sigma = {c.id: c.sigma for c in d.candidates}

    def predictions(i):
        def at(s):
            f = d.free[i]
            free = list(d.free)
            free[i] = dataclasses.replace(f, start=f.start * math.exp(float(s)))
            p, _ = sj.candidate_jacobians(d.replace(free=tuple(free)))
            return np.concatenate([p[c] / sigma[c] for c in keep])

        return at

    J = np.concatenate([jac[c] for c in keep])
    J_fd = np.stack(
        [
            np.asarray(finite_difference_jvp(predictions(i), 0.0, 1.0, scale=100.0))
            for i in range(3)
        ],
        axis=1,
    )
    assert np.max(np.abs(J - J_fd)) <= 1e-5 * np.max(np.abs(J))
    F, F_fd = J.T @ J, J_fd.T @ J_fd
    assert np.max(np.abs(F - F_fd)) <= 1e-5 * np.max(np.abs(F))
    # and per candidate: the F the design ranks by is J_c^T J_c of those rows
    res_f = {c: jac[c].T @ jac[c] for c in keep}
    np.testing.assert_allclose(sum(res_f.values()), F, rtol=1e-12)


def test_predicted_se_matches_spread_of_refits(example):
    # 400 simulated experiments (noise on the model's own predictions), each refitted by the
    # vmapped LM: the sd of ln(estimate) against the predicted relative SE. Closed-form
    # observables (wave speed, the rod's axial frequency, a static modulus) at 0.5-5 % noise
    # give relative SEs of ~2-3 %, where ln x is close to linear in the data (the bias of the
    # sd is O(SE) ~ 3 %); the sd of 400 draws has a sampling error of 1/sqrt(2 * 399) =
    # 3.5 %. The 20 % is > 4 sampling sigmas beyond both: measured 1.054 and 1.049.
    design, _ = example
    cands = (
        sj.Candidate("c", sigma=f"{0.005 * 116} ft/s", observable="wave_speed"),
        sj.Candidate("f", sigma="0.05 Hz", observable="axial_frequency_rod"),
        sj.Candidate("E", sigma="500 psi", observable="E"),
    )
    d = design.replace(free=design.free[:2], candidates=cands)
    chk = sj.spread_check(d, ["c", "f", "E"], n_draws=400, seed=0)
    assert chk.n_converged == 400
    for name, ratio in chk.ratio.items():
        assert abs(ratio - 1) < 0.2, (name, chk.predicted[name], chk.empirical[name])


def test_wave_speed_and_resonance_leave_Y0_unidentifiable(example):
    # Two scalars for three parameters: F has rank 2 (its third eigenvalue is round-off),
    # and the null direction loads on Y0 (and on E and lam_bar: the wave speed sees only
    # E lam_bar). No set of these candidates reaches the target, and the design says so.
    design, res = example
    scalars = tuple(c for c in design.candidates if c.kind == "scalar")
    only = sj.design_experiment(design.replace(candidates=scalars))
    assert only.full.rank == 2 and math.isinf(only.full.relative_se["Y0"])
    assert only.recommended is None
    assert "Y0" in only.unidentifiable and "eigenvalue" in only.unidentifiable["Y0"]
    # a time history fixes it: every parameter finite once the mid-span deflection is added
    fixed = res.score_set(["wave_speed", "resonance", "deflection_10g"])
    assert fixed.rank == 3 and all(math.isfinite(v) for v in fixed.relative_se.values())
    assert res.unidentifiable == {}
    # the shipped example's answer (fit/README.md): the 10 G base-force trace alone
    assert res.recommended is not None and res.recommended.ids == ("base_force_10g",)


def test_recommendation_is_the_smallest_set_meeting_the_target(example):
    # At 1 % no single candidate or pair suffices (the best pair leaves Y0 at 1.1 %): the
    # exhaustive search must return a triple, and no smaller set may meet the target.
    design, _ = example
    res = sj.design_experiment(design.replace(target_relative_se=0.01))
    rec = res.recommended
    assert rec is not None and rec.meets(0.01) and len(rec.ids) == 3
    assert not any(s.meets(0.01) for s in res.ranking if len(s.ids) < 3)
    same = [s for s in res.ranking if len(s.ids) == 3 and s.meets(0.01)]
    assert rec.log_det == max(s.log_det for s in same)
    # the greedy search (for many candidates) also ends at a set that meets the target
    greedy = sj.design_experiment(design.replace(target_relative_se=0.01, search="greedy"))
    assert greedy.recommended is not None and greedy.recommended.meets(0.01)
    assert "greedy" in greedy.search


def test_prior_information_adds_to_the_fisher_matrix(example):
    # A normal prior of sd s on Y0 adds (Y0 / s)^2 in ln Y0: it alone breaks the null
    # direction of wave speed + resonance, and the posterior SE of Y0 is at most its prior's.
    design, _ = example
    free = tuple(
        dataclasses.replace(f, prior_mean=f.start, prior_sd=0.1 * f.start) if f.name == "Y0" else f
        for f in design.free
    )
    scalars = tuple(c for c in design.candidates if c.kind == "scalar")
    res = sj.design_experiment(design.replace(free=free, candidates=scalars))
    assert res.prior_fisher[2, 2] == pytest.approx(100.0)
    assert res.full.rank == 3 and res.full.relative_se["Y0"] <= 0.1 * (1 + 1e-9)
    off = sj.design_experiment(design.replace(free=free, candidates=scalars, use_priors=False))
    assert off.full.rank == 2


def test_cli_design_end_to_end(example, tmp_path, capsys):
    out = tmp_path / "design"
    argv = ["design", str(EXAMPLE), "--out", str(out), "--set", "wave_speed+resonance"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "recommended: base_force_10g" in text and "not identifiable: E, lam_bar, Y0" in text
    assert {p.name for p in out.iterdir()} == {"design.json", "design.csv", "design.png"}
    doc = json.loads((out / "design.json").read_text())
    assert doc["schema_version"] == sj.SCHEMA_VERSION
    assert doc["recommended"]["ids"] == ["base_force_10g"]
    assert doc["asked"][0]["rank"] == 2 and doc["asked"][0]["relative_se"]["Y0"] is None
    rows = (out / "design.csv").read_text().splitlines()
    assert len(rows) == 1 + 2**6 - 1 and rows[0].startswith("set,size,n_data,log_det")


BAD = [
    ('sigma = "10 ft/s"', "sigma = 10", "[[candidate]] 1 ('wave_speed').sigma"),
    ('observable = "wave_speed"', 'observable = "speed"', ".observable: got 'speed'"),
    ('kind = "scalar"', 'kind = "scalar"\npulse = "constant"', ".pulse: a scalar candidate"),
    ("target_relative_se = 0.05", "target_relative_se = -1", "target_relative_se: got -1"),
]


@pytest.mark.parametrize("old,new,needle", BAD)
def test_cli_bad_candidate_exits_2_naming_the_key(tmp_path, capsys, old, new, needle):
    text = EXAMPLE.read_text().replace(old, new, 1)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "o"
    assert main(["design", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not out.exists()


def test_fisher_in_ln_x_does_not_depend_on_the_fit_transform(example):
    # F is in ln x whatever space the fit uses: bounds (a logit transform for lam_bar) give
    # the same F as the log transform, to round-off of the chain rule (1e-12). (The wave
    # speed, a closed form: the resonance's eigenproblem would compile again for the new
    # transform.)
    design, _ = example
    scalars = tuple(c for c in design.candidates if c.id == "wave_speed")
    free = tuple(
        dataclasses.replace(f, lower=0.1, upper=0.9) if f.name == "lam_bar" else f
        for f in design.free
    )
    a = sj.design_experiment(design.replace(candidates=scalars))
    b = sj.design_experiment(design.replace(candidates=scalars, free=free))
    for c in scalars:
        np.testing.assert_allclose(b.fisher[c.id], a.fisher[c.id], rtol=1e-12, atol=1e-12)
