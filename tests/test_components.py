"""A material law of one's own (docs/components.md), written outside the package as a user
writes it (docs/examples/strain_stiffening.py: sigma = E eps (1 - beta eps)), run and
fitted through the public API alone, and checked against an independent finite-difference
solution with the same law added (tests/reference_fd_law.py)."""

import re
import sys
import textwrap
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from reference_fd_law import fd_solve_law

import spinejax as sj

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "docs" / "examples"))
from strain_stiffening import StrainStiffening  # noqa: E402

PAPER = sj.Properties.paper_1970()
TS = np.linspace(0.0, 0.030, 61)  # s: the 20 ms drop and 10 ms after it
DROP = sj.half_sine(16, "20 ms")
BETA = 3.0  # measured: the elastic column's base force is 4.9 % of peak off the law's


def _fd(G: float, beta: float, ts: np.ndarray, n_cells: int = 256) -> dict:
    """The FD reference's base force [N] and mid-span offset [m] under a G-level half-sine
    of 20 ms, with the law, in SI from the paper's units."""
    T, L, lam, Y0 = (float(v) for v in (PAPER.time_unit, PAPER.L_nd, PAPER.lam_nd, PAPER.Y0_nd))
    au, dur = float(PAPER.accel_unit), 0.020

    def a(t):
        return G * sj.G0 / au * np.sin(np.pi * t * T / dur) if t * T < dur else 0.0

    fd = fd_solve_law(L, lam, Y0, a, ts / T, beta=beta, n_cells=n_cells)
    return dict(
        base_force=fd["base_force"] * float(PAPER.force_unit),
        head_force=fd["head_force"] * float(PAPER.force_unit),
        midspan_offset=fd["midspan_deflection"] * float(PAPER.r),  # the FD's is the total y
    )


def _solve(material, n_axial=16, n_bending=8, ts=TS, **kw):
    opts = sj.SolveOptions(material=material, n_axial=n_axial, n_bending=n_bending, ts=ts)
    return sj.simulate(PAPER, DROP, options=opts, **kw)


#: One axial frequency: the scalar data of the campaigns below (nothing is fitted there).
SCALARS = "id,observable,value,sigma,unit\nf1,axial_frequency,10,1,Hz\n"


def _load(tmp_path, campaign: str):
    """The campaign of the TOML text ``campaign`` (dedented), written in ``tmp_path``."""
    path = tmp_path / "c.toml"
    path.write_text(textwrap.dedent(campaign))
    return sj.load_campaign(path)


def _err(r, ref: dict, ch: str) -> float:
    return float(np.max(np.abs(np.asarray(getattr(r, ch)) - ref[ch])) / np.max(np.abs(ref[ch])))


def test_the_law_at_beta_0_is_the_papers_column(measured):
    # The law's every integral is the quadrature, the built-in Elastic's linear part the
    # exact modal k W: equal to round-off only if the quadrature is exact for the modes (the
    # default n_quad's claim). n_tail = 0 for Elastic too: the closed-form tail is the
    # built-in linear rod's and is off for a law of one's own.
    own = _solve(StrainStiffening(beta=0.0))
    ref = _solve(sj.Elastic(), n_tail=0)
    for ch in ("base_force", "head_force", "midspan_deflection", "max_stress", "strain_energy"):
        a, b = np.asarray(getattr(own, ch)), np.asarray(getattr(ref, ch))
        measured(f"law_beta0_{ch}", np.max(np.abs(a - b)) / np.max(np.abs(b)), tol=1e-10)


@pytest.mark.verification
def test_the_law_agrees_with_the_fd_reference_with_the_same_law_and_converges(measured):
    # FD on 256 cells, unsplit: a smooth pulse, so its own error is ~h^2, measured 3e-4 of
    # peak against 32/16 modes. The modal error falls with the modes (measured base force
    # 9.0e-3, 1.1e-3, 2.9e-4 at 8/4, 16/8, 32/16 modes); and the law matters: the elastic
    # column is 4.9 % of peak off the FD with the law, far outside these bars.
    fd = _fd(16.0, BETA, TS)
    law = StrainStiffening(beta=BETA)
    errs = [_err(_solve(law, na, nb), fd, "base_force") for na, nb in ((8, 4), (16, 8), (32, 16))]
    assert errs[0] > 2 * errs[1] > 4 * errs[2], errs
    for (na, nb), err in zip(((8, 4), (16, 8), (32, 16)), errs):
        measured(f"law_vs_fd_base_force_{na}_{nb}", err, tol=1e-3 if na == 32 else None)
    fine = _solve(law, 32, 16)
    measured("law_vs_fd_head_force_32_16", _err(fine, fd, "head_force"), tol=1.5e-3)
    measured("law_vs_fd_midspan_offset_32_16", _err(fine, fd, "midspan_offset"), tol=1e-3)
    elastic = _err(_solve(sj.Elastic(), 32, 16), fd, "base_force")
    measured("law_vs_fd_elastic_base_force", elastic, lo=0.03)


def test_the_law_conserves_energy_and_a_new_beta_compiles_nothing(measured):
    # An elastic law stores what the base puts in: the dissipated-energy channel (the
    # balance base_work - kinetic - strain) stays at the time stepping's error, rtol 1e-8
    # of the work (measured 3e-9); with the stored energy the law's own integral, a wrong
    # energy or a force that is not its derivative breaks the balance at O(beta eps) = 20 %.
    r = _solve(StrainStiffening(beta=BETA))
    work = np.max(np.abs(np.asarray(r.base_work)))
    measured("law_energy_balance", np.max(np.abs(np.asarray(r.dissipated_energy))) / work, 1e-7)
    n0 = sj.compile_count()
    r2 = _solve(StrainStiffening(beta=1.5))
    assert sj.compile_count() == n0  # beta is a leaf: the same program
    assert not np.allclose(np.asarray(r2.base_force), np.asarray(r.base_force))


@pytest.mark.verification  # two programs (the gradient's, the plain solve's): ~11 s
def test_the_gradient_in_beta_matches_central_differences(measured):
    # d(peak base force)/d beta through the solve (reverse mode) against central
    # differences of step 1e-3 (truncation ~1e-6 relative, the solves' rtol 1e-8 divided
    # by the step ~1e-5): bar 1e-4.
    def peak(beta):
        opts = sj.SolveOptions(
            material=StrainStiffening(beta=beta), n_axial=8, n_bending=4, ts=TS[:41]
        )
        return jnp.max(sj.simulate(PAPER, DROP, options=opts).base_force)

    g = jax.grad(peak)(jnp.asarray(BETA))
    h = 1e-3
    cd = (peak(jnp.asarray(BETA + h)) - peak(jnp.asarray(BETA - h))) / (2 * h)
    measured("law_grad_beta", abs(float(g) - float(cd)) / abs(float(cd)), tol=1e-4)
    assert float(cd) > 0


def test_what_the_law_cannot_run_with_is_refused():
    with pytest.raises(sj.OptionError, match="material: got 'StrainStiffening' with kin"):
        sj.SolveOptions(material=StrainStiffening(beta=1.0), kinematics="exact")
    with pytest.raises(sj.OptionError, match="material: got 'maxwell', expected one of"):
        sj.SolveOptions(material="maxwell")
    with pytest.raises(sj.CampaignError, match="StrainStiffening has no parameter 'gamma'"):
        sj.Problem(
            base=PAPER,
            free=(sj.FreeParameter("material.gamma", 1.0),),
            scalars=(sj.ScalarData("f1", "axial_frequency", "10 Hz", "1 Hz"),),
            options=sj.FIT_OPTIONS.replace(material=StrainStiffening()),
        )


@pytest.mark.verification
def test_a_fit_recovers_e_and_beta_of_fd_drop_tests_inside_its_intervals(measured):
    # Two drop tests (8 and 16 G half-sines of 20 ms: the law's effect grows with the
    # strain, so the two levels separate beta from E), the FD reference's base force with
    # the law at 60 times, Gaussian noise of 2 % of each test's peak (seed fixed). The
    # model's own error at the fit's 16/8 modes is 1.1e-3 of peak (above), 20x below the
    # noise, so the intervals are the data's. The Wald intervals (Gauss-Newton, in the
    # bounded parameters' logit space): the profile intervals' located ends would triple
    # the test's time, and on this near-linear problem they agree with the Wald ones to 3 %
    # of their width (measured: E 6.81e7 Pa, Wald (6.61e7, 7.01e7), profile (6.61e7,
    # 7.00e7), truth 6.89e7; beta 3.16, Wald (1.90, 4.44), profile (1.95, 4.47), truth 3).
    rng = np.random.default_rng(7)
    ts = np.linspace(0.0005, 0.030, 60)
    series = []
    for G in (8.0, 16.0):
        bf = _fd(G, BETA, ts)["base_force"]
        sigma = 0.02 * float(np.max(bf))
        series.append(
            sj.SeriesData(
                id=f"drop_{G:g}g",
                pulse=sj.half_sine(G, "20 ms"),
                times=ts,
                channels={"base_force": bf + sigma * rng.standard_normal(ts.size)},
                sigmas={"base_force": f"{sigma} N"},
            )
        )
    problem = sj.Problem(
        base=PAPER,
        free=(
            sj.FreeParameter("E", "5000 psi", lower="2000 psi", upper="20000 psi"),
            sj.FreeParameter("material.beta", 1.0, lower=-10.0, upper=20.0),
        ),
        series=tuple(series),
        options=sj.FIT_OPTIONS.replace(material=StrainStiffening(beta=1.0)),
    )
    res = sj.fit(problem, multistart=2, profile=False)
    assert res.converged
    truth = {"E": float(PAPER.E), "material.beta": BETA}
    for name, value in truth.items():
        lo, hi = res.wald95[name]
        assert lo is not None and hi is not None and lo < value < hi, (name, lo, hi)
        for what, v in (
            ("estimate", res.estimate[name]),
            ("low", lo),
            ("high", hi),
            ("truth", value),
        ):
            measured(f"law_fit_{name}_{what}", v)
        assert res.verdict[name] == "identifiable"
    # the estimate is the law's: the fitted beta is far from the elastic column's 0
    assert res.wald95["material.beta"][0] > 1.0


# ---- a seat cushion of one's own (docs/examples/stiffening_foam.py) ----------------------

from stiffening_foam import StiffeningFoam  # noqa: E402

FOAM_PROPS = sj.Properties.paper_1970(cushion_stiffness="80 kN/m", base_mass="10 kg")
FOAM_OPTS = sj.SolveOptions(duration="30 ms", n_save=61, n_axial=8, n_bending=6)


def test_a_cushion_of_ones_own_conserves_energy_and_reduces_to_the_linear_one():
    # With d_lock far beyond any compression the foam is the built-in linear cushion: the
    # same to round-off (measured 6e-12 of peak), since the law's extra force and energy are
    # (d / d_lock)^2 = 1e-12 of its own. Undamped (cushion_damping 0) and elastic, the
    # model stores what the seat pan puts in: dissipated_energy = base_work - kinetic -
    # strain is the time stepping's error (measured 8e-11 of the work, rtol 1e-8): the
    # foam's stored energy is the integral of its force, or the balance breaks at the size
    # of the nonlinearity (the foam's peak seat force is 2.9x the linear one's).
    pulse = sj.half_sine(15, "30 ms")
    linear = sj.simulate(FOAM_PROPS, pulse, options=FOAM_OPTS, seat="cushion")
    far = sj.simulate(FOAM_PROPS, pulse, options=FOAM_OPTS, seat=StiffeningFoam(d_lock=1e6))
    for ch in ("seat_force", "cushion_compression", "base_force", "strain_energy"):
        a, b = np.asarray(getattr(far, ch)), np.asarray(getattr(linear, ch))
        assert np.max(np.abs(a - b)) < 1e-9 * np.max(np.abs(b)), ch
    n0 = sj.compile_count()
    foam = sj.simulate(FOAM_PROPS, pulse, options=FOAM_OPTS, seat=StiffeningFoam(d_lock=1.0))
    assert sj.compile_count() == n0  # d_lock is a leaf: the same program
    work = np.max(np.abs(np.asarray(foam.base_work)))
    assert np.max(np.abs(np.asarray(foam.dissipated_energy))) < 1e-8 * work
    assert np.max(foam.seat_force) > 2 * np.max(linear.seat_force)
    with pytest.raises(sj.OptionError, match="seat: got 'StiffeningFoam' with kinematics"):
        sj.SolveOptions(seat=StiffeningFoam(), kinematics="exact")


def test_a_component_class_instead_of_an_instance_says_so():
    with pytest.raises(sj.OptionError, match=r"material: got the class StrainStiffening, exp"):
        sj.SolveOptions(material=StrainStiffening)
    with pytest.raises(sj.OptionError, match=r"seat: got SLS\(\), expected one of \['rigid'"):
        sj.SolveOptions(seat=sj.SLS())


def test_a_campaign_file_names_a_law_of_ones_own_and_frees_its_parameter(tmp_path):
    # The CLI's way in: [model] names the class by its file (relative to the campaign) with
    # its parameters, [free."material.beta"] frees one; load_campaign gives the Problem the
    # Python API builds (the fit itself is test_a_fit_recovers_..., through the same Problem).
    example = Path(__file__).resolve().parents[1] / "docs" / "examples" / "strain_stiffening.py"
    (tmp_path / "law.py").write_text(example.read_text())
    (tmp_path / "s.csv").write_text(SCALARS)
    campaign = """
        [model]
        material = { class = "law.py:StrainStiffening", beta = 2.0 }
        [free.E]
        start = "6000 psi"
        [free."material.beta"]
        start = 1.0
        lower = -10.0
        upper = 20.0
        [scalars]
        file = "s.csv"
    """
    problem = _load(tmp_path, campaign).problem
    assert problem.names == ["E", "material.beta"]
    assert type(problem.options.material).__name__ == "StrainStiffening"
    assert float(problem.options.material.beta) == 2.0
    assert float(problem.solve_options(problem.z0()).material.beta) == pytest.approx(1.0)
    bad = campaign.replace("law.py:StrainStiffening", "law.py:Stiffening")
    with pytest.raises(sj.CampaignError, match="law.py:Stiffening'.*has no class Stiffening"):
        _load(tmp_path, bad)
    bad = campaign.replace("beta = 2.0 }", 'beta = "2 psi" }')
    with pytest.raises(sj.CampaignError, match="material.beta: got '2 psi', expected a plain"):
        _load(tmp_path, bad)
    bad = campaign.replace('[free."material.beta"]', '[free."material.gamma"]')
    with pytest.raises(sj.CampaignError, match="StrainStiffening has no parameter 'gamma'"):
        _load(tmp_path, bad)


def test_equal_options_with_components_compare_equal():
    # the Monte Carlo engine caches its sharded program by its settings (which hold the
    # options): equal options must compare and hash equal, or every run compiles again
    for kw in (dict(seat="cushion"), dict(material="sls"), dict(material=StrainStiffening(2.0))):
        a, b = sj.SolveOptions(**kw), sj.SolveOptions(**kw)
        assert a == b and hash(a) == hash(b), kw


def test_the_command_line_runs_a_law_of_ones_own_as_the_python_api_does(
    tmp_path, monkeypatch, capsys
):
    # --material FILE.py:Class (relative to the working directory, its parameters at their
    # defaults) is the Python API's material=StrainStiffening(): the same peaks to round-off
    # (the same program: the CLI's half-sine and save times are _solve's)
    import json

    from spinejax._cli.main import main

    example = Path(__file__).resolve().parents[1] / "docs" / "examples" / "strain_stiffening.py"
    (tmp_path / "law.py").write_text(
        example.read_text().replace("beta: float = 0.0", "beta: float = 3.0")
    )
    monkeypatch.chdir(tmp_path)
    flags = ["--gz", "16", "--pulse", "half-sine:20", "--duration-ms", "30"]
    flags += ["--save-every-ms", "0.5", "--n-axial", "16", "--n-bending", "8", "--no-figures"]
    assert main(["simulate", "--material", "law.py:StrainStiffening", *flags, "--out", "o"]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["settings"]["viscoelastic"] == "StrainStiffening"
    api = _solve(StrainStiffening(beta=BETA))
    peak = summary["peaks"]["base_force_max"]["value_si"]
    assert peak == pytest.approx(float(np.max(np.asarray(api.base_force))), rel=1e-12)
    for bad, says in (
        ("nofile.py:X", "no file"),
        ("law.py:Nope", "law.py has no class Nope"),
        ("plastic", r"expected one of \['elastic'"),
    ):
        assert main(["simulate", "--material", bad, *flags]) == 2, bad
        err = capsys.readouterr().err
        assert re.search(f"argument --material/--viscoelastic: .*{says}", err), err


def test_the_kinematics_is_a_component_with_its_refusals():
    # the name and the object are one option; a kinematics of one's own is refused (the
    # solve has the two), and so are the combinations the exact chain cannot run with
    assert sj.SolveOptions(kinematics="exact") == sj.SolveOptions(kinematics=sj.Exact())
    assert sj.SolveOptions().kinematics == sj.Moderate() and sj.Moderate().modal
    assert not sj.Exact().modal and sj.Exact().label == "exact"

    class Sideways(sj.Moderate):
        pass

    with pytest.raises(sj.OptionError, match=r"kinematics: got Sideways\(\), expected one of"):
        sj.SolveOptions(kinematics=Sideways())
    with pytest.raises(sj.OptionError, match="material: got 'StrainStiffening' with kinematics"):
        sj.SolveOptions(material=StrainStiffening(), kinematics=sj.Exact())


class Harness(sj.Restraint):
    """A restraint of one's own, as a user writes it: the built-in linear one's spring and
    dashpot per unit length, carried as its own constants (non-dimensional: k r^2 / (A E),
    c c r / (A E))."""

    k: float = 0.0
    c: float = 0.0

    def stiffness(self):
        return self.k

    def force(self, modal, Y, Yd):
        return self.c * modal.L * Yd + self.k * modal.L * (Y - modal.Yrest)

    def stored_energy(self, modal, Y):
        return 0.5 * self.k * modal.L * jnp.sum((Y - modal.Yrest) ** 2)

    def dissipated_power(self, modal, Y, Yd):
        return jnp.sum(self.c * modal.L * Yd**2)


def test_a_restraint_of_ones_own_is_the_built_in_one_with_its_constants():
    # The same law through the component's interface: the built-in's response from the
    # properties and one's own from its fields agree to 1e-12 of peak (measured: bit for
    # bit, the same arithmetic; the model asks either the same questions); the undamped
    # one's energy closes on the work; with the exact chain it is refused, naming it.
    props = PAPER.replace(restraint_stiffness="20 kN/m**2", restraint_damping="300 N*s/m**2")
    built_in = sj.LinearRestraint().prepare(props)
    own = Harness(k=float(built_in.k), c=float(built_in.c))
    opts = sj.SolveOptions(n_axial=8, n_bending=4, ts=TS)
    a = sj.simulate(props, DROP, options=opts)
    b = sj.simulate(PAPER, DROP, options=opts.replace(restraint=own))
    assert np.max(np.abs(np.asarray(a.midspan_deflection))) > 0
    for ch in ("base_force", "midspan_deflection", "max_stress", "dissipated_energy"):
        x, y = np.asarray(getattr(a, ch)), np.asarray(getattr(b, ch))
        assert np.max(np.abs(x - y)) <= 1e-12 * np.max(np.abs(x)), ch
    # undamped: the balance base_work - kinetic - strain (the restraint's spring in the
    # strain) stays at the time stepping's error (rtol 1e-8), as for the laws above
    undamped = sj.simulate(PAPER, DROP, options=opts.replace(restraint=Harness(k=own.k)))
    work = np.max(np.abs(np.asarray(undamped.base_work)))
    assert np.max(np.abs(np.asarray(undamped.dissipated_energy))) < 1e-7 * work
    # and a new constant is a new leaf of the same program
    n0 = sj.compile_count()
    sj.simulate(PAPER, DROP, options=opts.replace(restraint=Harness(k=2 * own.k)))
    assert sj.compile_count() == n0
    with pytest.raises(sj.OptionError, match="restraint: got 'Harness' with kinematics='exact'"):
        sj.SolveOptions(restraint=own, kinematics="exact")


def test_a_campaign_names_a_restraint_of_ones_own_and_frees_its_constant(tmp_path):
    # the restraint goes the material's way in a file (nothing is solved here): its class by
    # its file, its constants as plain numbers, [free."restraint.k"] accepted and checked
    import inspect

    (tmp_path / "harness.py").write_text(
        "import jax.numpy as jnp\nimport spinejax as sj\n\n\n" + inspect.getsource(Harness)
    )
    (tmp_path / "s.csv").write_text(SCALARS)
    campaign = """
        [model]
        restraint = { class = "harness.py:Harness", k = 0.5 }
        [free."restraint.k"]
        start = 0.25
        lower = 0.0
        upper = 5.0
        [scalars]
        file = "s.csv"
    """
    problem = _load(tmp_path, campaign).problem
    assert problem.names == ["restraint.k"]
    assert type(problem.options.restraint).__name__ == "Harness"
    assert float(problem.options.restraint.k) == 0.5
    assert float(problem.solve_options(problem.z0()).restraint.k) == pytest.approx(0.25)
    bad = campaign.replace('"restraint.k"', '"restraint.stiffness"')
    with pytest.raises(sj.CampaignError, match="Harness has no parameter 'stiffness'"):
        _load(tmp_path, bad)


def test_a_component_parameter_is_sampled_under_vmap():
    # "sampled": a batch over beta is one vmapped program of the law's parameter (a leaf),
    # each sample equal to its own solve (rel 1e-11: the same arithmetic, batched; measured
    # 1.4e-13)
    opts = sj.SolveOptions(n_axial=8, n_bending=4, ts=TS)

    def peak(beta):
        r = sj.simulate(PAPER, DROP, options=opts.replace(material=StrainStiffening(beta=beta)))
        return r.base_force.max()

    betas = jnp.array([0.0, 1.5, 3.0])
    batched = np.asarray(jax.vmap(peak)(betas))
    each = np.array([float(peak(b)) for b in np.asarray(betas)])
    assert np.max(np.abs(batched - each) / np.abs(each)) < 1e-11
    assert batched[2] > batched[0]  # stiffer in compression: a larger peak force
