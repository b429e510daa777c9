"""Results in a notebook (issue 31, in part): value reprs and a DataFrame of a response,
in the units asked for, equal to the CLI's CSV columns."""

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
