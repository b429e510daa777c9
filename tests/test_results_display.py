"""Results in a notebook (issue 31, in part): value reprs and a DataFrame of a response,
in the units asked for, equal to the CLI's CSV columns."""

import dataclasses
import sys
import warnings

import jax.numpy as jnp
import numpy as np
import pytest
from canonical import TINY

import spinejax as sj


def test_properties_repr_shows_values_with_units(paper):
    # was: equinox's Properties(E=weak_f64[], ...), no values
    text = repr(paper)
    assert text.startswith("Properties(E=6.89476e+07 Pa, A=0.00116129 m^2, r=0.0133858 m,")
    assert "lam_bar=0.33," in text and "kv_tau" not in text  # defaults are not shown
    refined = paper.replace(kv_tau="1 ms", E=jnp.array([5e7, 6e7]))
    assert "E=[5e+07..6e+07 Pa][2]" in repr(refined) and "kv_tau=0.001 s" in repr(refined)


@pytest.fixture(scope="module")
def run():
    paper = sj.Properties.paper_1970()
    return sj.simulate(paper, sj.constant(20.0), options=TINY)


def test_to_dataframe_is_the_csv_columns(run):
    df = run.to_dataframe("imperial")
    cols = run.columns("imperial")
    assert list(df.columns) == list(cols)
    for k, v in cols.items():
        np.testing.assert_array_equal(df[k].to_numpy(), v)
    assert len(df) == TINY.n_save
    # the unit system's name in either case (was: "SI" refused)
    assert list(run.to_dataframe("SI").columns) == list(run.columns("si"))
    with pytest.raises(sj.OptionError, match=r"units: got 'furlong'"):
        run.columns("furlong")


def test_to_dataframe_of_a_batch_has_a_sample_column(paper):
    batch = paper.replace(E=paper.E * jnp.array([0.9, 1.1]))
    rb = sj.simulate_batch(batch, sj.constant(20.0), options=TINY)
    df = rb.to_dataframe()
    assert list(df.columns[:2]) == ["sample", "t_ms"] and len(df) == 2 * TINY.n_save
    one = df[df["sample"] == 1]
    np.testing.assert_array_equal(one["base_force_N"].to_numpy(), np.asarray(rb.base_force[1]))


# ---- a posterior for a reader: format_posterior, repr, to_arviz ---------------------------
PSI = 6894.757293168361  # Pa


class _BigProblem:
    """Stands in for the nested Problem: what a dataclass repr would dump."""

    def __repr__(self):
        return "Problem(" + "x" * 5000 + ")"


@pytest.fixture(scope="module")
def post():
    """A Posterior of E (shown in psi) and lam_bar from 4 AR(1) chains (phi = 0.5) x 500
    draws, with the project's own R-hat and ESS of them (blackjax, as sample_posterior)."""
    from spinejax._fit.posterior import diagnostics

    rng = np.random.default_rng(0)
    z = np.zeros((4, 500, 2))
    e = rng.normal(size=z.shape)
    for t in range(1, 500):
        z[:, t] = 0.5 * z[:, t - 1] + e[:, t]
    x = np.stack([7400 * PSI * (1 + 0.02 * z[..., 0]), 0.33 + 0.01 * z[..., 1]], axis=-1)
    rhat, ess = diagnostics(x)
    params = {}
    for i, (n, unit, shown) in enumerate(
        [("E", "Pa", ("psi", 1 / PSI)), ("lam_bar", "1", ("", 1.0))]
    ):
        flat = x[..., i].ravel()
        lo, hi = np.quantile(flat, [0.025, 0.975])
        params[n] = sj.ParameterPosterior(
            name=n,
            unit=unit,
            samples=x[..., i],
            mean=float(flat.mean()),
            sd=float(flat.std(ddof=1)),
            median=float(np.median(flat)),
            ci_95=(float(lo), float(hi)),
            rhat=float(rhat[i]),
            ess=float(ess[i]),
            shown=shown,
        )
    return sj.Posterior(
        problem=_BigProblem(),  # type: ignore[arg-type]
        parameters=params,
        samples=x,
        num_chains=4,
        num_warmup=100,
        num_samples=500,
        seed=3,
        start="fit",
        divergences=0,
        acceptance_rate=0.81,
        step_size=np.full(4, 0.4),
        gradients=8000,
        seconds=12.0,
        compile_seconds=5.0,
        passed=True,
        warnings=(),
    )


def test_format_posterior_is_a_table_in_the_campaigns_units(post):
    text = sj.format_posterior(post)
    lines = text.splitlines()
    assert (
        lines[0]
        == "posterior (NUTS): 4 chains x 500 draws after 100 warmup steps, 12 s (5 s compiling)"
    )
    assert lines[1].split() == "parameter unit mean sd 2.5 % 50 % 97.5 % R-hat ESS".split()
    e = post.parameters["E"]
    q = np.quantile(e.samples.ravel(), [0.025, 0.5, 0.975]) / PSI
    row = lines[2].split()
    assert row[:2] == ["E", "psi"]
    # the values in psi (7400 psi +- 2 %), not Pa
    assert float(row[2]) == pytest.approx(e.mean / PSI, rel=1e-5) and 7300 < float(row[2]) < 7500
    assert float(row[3]) == pytest.approx(e.sd / PSI, rel=1e-3)
    np.testing.assert_allclose([float(v) for v in row[4:7]], q, rtol=1e-5)
    assert float(row[7]) == pytest.approx(e.rhat, abs=1e-4) and float(row[8]) == round(e.ess)
    assert lines[3].split()[:2] == ["lam_bar", "1"]
    assert lines[-1] == (
        "divergences = 0, acceptance = 0.81, diagnostics: pass (R-hat < 1.01, ESS > 100)"
    )
    failed = dataclasses.replace(post, passed=False, warnings=("E: R-hat 1.02 >= 1.01",))
    assert sj.format_posterior(failed).endswith("diagnostics: FAIL: E: R-hat 1.02 >= 1.01")


def test_posterior_repr_is_one_short_line(post):
    # was: the dataclass repr, the whole nested problem and every draw
    text = repr(post)
    assert "xxxx" not in text and len(text) < 200 and "\n" not in text
    e = post.parameters["E"]
    assert text.startswith(f"Posterior(E={e.mean / PSI:.5g} +- {e.sd / PSI:.3g} psi (R-hat ")
    assert "4 chains x 500 draws, 0 divergences, passed)" in text


def test_to_arviz_agrees_with_the_projects_diagnostics(post):
    az = pytest.importorskip("arviz")
    idata = post.to_arviz()
    e = idata.posterior["E"]
    assert e.dims == ("chain", "draw") and e.shape == (4, 500)
    assert e.attrs["units"] == "psi" and e.attrs["si_unit"] == "Pa"
    np.testing.assert_allclose(
        e.values * e.attrs["to_si"], post.parameters["E"].samples, rtol=1e-14
    )
    assert idata.posterior["lam_bar"].attrs["units"] == "1"
    si = post.to_arviz(units="si").posterior["E"]
    np.testing.assert_array_equal(si.values, post.parameters["E"].samples)
    assert si.attrs["units"] == "Pa"
    for n in ("E", "lam_bar"):
        p = post.parameters[n]
        # method="identity": Gelman-Rubin's R-hat and Geyer's ESS on the draws as they are,
        # the estimators blackjax (the project's) computes: the same numbers to rounding for
        # R-hat; ESS to 1 % (the two truncate the autocorrelation sum slightly differently:
        # 0.2 % apart on independent draws, measured)
        assert float(az.rhat(idata, method="identity")[n]) == pytest.approx(p.rhat, rel=1e-9)
        assert float(az.ess(idata, method="identity")[n]) == pytest.approx(p.ess, rel=0.01)
        # ArviZ's defaults (rank-normalized split R-hat, bulk ESS) are other estimators of the
        # same quantities: on well-mixed chains within 0.01 and 10 %
        assert float(az.rhat(idata)[n]) == pytest.approx(p.rhat, abs=0.01)
        assert float(az.ess(idata)[n]) == pytest.approx(p.ess, rel=0.1)
    summary = az.summary(idata, kind="stats")
    assert summary.loc["E", "mean"] == pytest.approx(post.parameters["E"].mean / PSI, abs=0.01)
    with pytest.raises(sj.OptionError, match=r"units: got 'psi'"):
        post.to_arviz(units="psi")


def test_to_arviz_without_arviz_names_the_extra(post, monkeypatch):
    monkeypatch.setitem(sys.modules, "arviz", None)  # import arviz raises ImportError
    with pytest.raises(ImportError, match=r"pip install spinejax\[arviz\]"):
        post.to_arviz()


# ---- Monte Carlo in memory, its units named ---------------------------------------------
MC_BODY = """
[forcing]
gz = 20
[properties]
E = {dist = "lognormal", median = "10000 psi", gsd = 1.3}
"""


@pytest.fixture(scope="module")
def mc_spec(uq_small):
    return sj.parse_spec(uq_small(MC_BODY), "mem.toml")


@pytest.fixture(scope="module")
def mem(mc_spec, tmp_path_factory):
    here = tmp_path_factory.mktemp("cwd")
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(here)
        res = sj.run_mc(mc_spec, 16, seed=2, chunk=16, progress=False)  # no folder named
    assert list(here.iterdir()) == []  # nothing written
    return res


def test_run_mc_in_memory_equals_the_run_in_a_folder(mem, mc_spec, tmp_path):
    # was: run_mc needed a folder (TypeError without out_dir)
    assert mem.out_dir is None and mem.files == () and len(mem.samples) == 16
    assert repr(mem).startswith("McResult(16 samples in memory, 0 files;")
    disk = sj.run_mc(mc_spec, 16, tmp_path / "run", seed=2, chunk=16, progress=False, figures=False)
    assert (tmp_path / "run" / "samples.parquet").is_file()
    for col in ("E", "peak_stress_total", "dri", "ok"):
        np.testing.assert_array_equal(mem.samples[col].to_numpy(), disk.samples[col].to_numpy())
    assert (
        mem.summary.outputs["peak_stress_total"].stats
        == disk.summary.outputs["peak_stress_total"].stats
    )
    with pytest.raises(sj.OptionError, match=r"resume=True: a run in memory .* pass out_dir"):
        sj.run_mc(mc_spec, 16, resume=True)


def test_mc_samples_and_summary_name_their_units(mem):
    # was: the summary's mean peak stress 2633 (psi) beside mc.samples' 18,155,610 (Pa), with
    # nothing in the names to tell them apart
    o = mem.summary.outputs["peak_stress_total"]
    assert (o.unit, o.unit_si) == ("psi", "Pa") and "[imperial units]" in repr(mem)
    assert mem.units["peak_stress_total"] == "Pa" and mem.units["E"] == "Pa"
    assert mem.samples.attrs["units"] == mem.units
    df = mem.to_dataframe()  # the SI unit in every dimensional column's name
    assert {"peak_stress_total_Pa", "E_Pa", "prop_A_m2", "t_peak_stress_s"} <= set(df.columns)
    assert "peak_stress_total" not in df.columns and "dri" in df.columns  # DRI: dimensionless
    ok = mem.samples["ok"].to_numpy(bool)
    pa = df["peak_stress_total_Pa"].to_numpy()[ok]
    assert o.stats["mean"] == pytest.approx(pa.mean() / PSI, rel=1e-9)
    assert 50 < o.stats["mean"] < 500 and pa.mean() > 3e5  # psi beside Pa
    table = mem.summary_dataframe()
    row = table[table["name"] == "peak_stress_total"].iloc[0]
    assert row["unit"] == "psi" and row["mean"] == pytest.approx(o.stats["mean"], rel=1e-12)


def test_progress_is_tqdm_auto_the_notebook_bar_in_a_notebook(mc_spec, monkeypatch):
    # was: tqdm's text bar always, also in a notebook
    import tqdm
    import tqdm.auto

    made = []

    class Auto(tqdm.tqdm):  # what tqdm.auto gives: the widget bar under a Jupyter kernel
        def __init__(self, *a, **k):
            made.append(k["total"])
            super().__init__(*a, **k)

    monkeypatch.setattr(tqdm.auto, "tqdm", Auto)
    res = sj.run_mc(mc_spec, 16, seed=2, chunk=16, progress=True)  # in memory, with a bar
    assert made == [16] and len(res.samples) == 16

    class NoWidgets(tqdm.tqdm):  # tqdm.notebook in a kernel without ipywidgets
        def __init__(self, *a, **k):
            raise ImportError("IProgress not found. Please update jupyter and ipywidgets.")

    from spinejax._misc import progress

    monkeypatch.setattr(tqdm.auto, "tqdm", NoWidgets)
    with progress(3, desc="x") as bar:  # falls back to the text bar
        bar.update(3)
    assert type(bar) is tqdm.tqdm and bar.n == 3


def test_plot_posterior_warns_as_python_warns_not_through_the_root_logger(post, tmp_path, caplog):
    # was: corner's "Too few points to create valid contours" on the root logger
    few = {n: dataclasses.replace(p, samples=p.samples[:, :3]) for n, p in post.parameters.items()}
    short = dataclasses.replace(post, parameters=few, num_samples=3)
    with pytest.warns(UserWarning, match=r"plot_posterior: corner: Too few points") as rec:
        sj.plot_posterior(short, tmp_path / "post.png")
    assert rec[0].filename == __file__ and not caplog.records
    assert (tmp_path / "post.png").stat().st_size > 10_000


def test_plot_response_without_fields_says_which_option(run, tmp_path):
    # was: only matplotlib's "No artists with labels found to put in legend"
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        sj.plot_response(run, tmp_path / "r.png")
    msgs = [str(w.message) for w in rec]
    assert len(msgs) == 1 and "no span-wise fields" in msgs[0] and "fields=True" in msgs[0]
    assert rec[0].filename == __file__
    assert (tmp_path / "r.png").stat().st_size > 10_000


def test_pulse_reprs_show_values():
    # was: HalfSine(amplitude=weak_f64[], duration=weak_f64[])
    assert repr(sj.half_sine(20, "30 ms")) == "HalfSine(half-sine:30, 20 G)"
    assert repr(sj.constant(12.5)) == "Constant(constant, 12.5 G)"


def test_the_stress_maps_cells_are_centred_on_the_saved_times_and_stations():
    # the map is drawn as one image (pcolorfast) on these edges: each cell centred on its
    # saved time or station as pcolormesh's shading="auto" centres it, half a cell beyond
    # the ends; between unevenly spaced neighbours the edge is their midpoint
    from spinejax._report.plots import _cell_edges

    t = np.linspace(0.0, 40.0, 401)
    e = _cell_edges(t)
    assert e.shape == (402,)
    np.testing.assert_allclose(0.5 * (e[1:] + e[:-1]), t, atol=1e-12)
    np.testing.assert_allclose(e[[0, -1]], [-0.05, 40.05], atol=1e-12)
    np.testing.assert_allclose(_cell_edges(np.array([0.0, 1.0, 3.0])), [-0.5, 0.5, 2.0, 4.0])
    np.testing.assert_allclose(_cell_edges(np.array([2.0])), [1.5, 2.5])
