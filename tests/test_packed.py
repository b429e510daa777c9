"""The batch as one system (``simulate_batch(stepping="shared")``): the same answers as
per-sample solves, shared matrices where the properties allow, failures kept to their sample,
no recompilation on new values."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from canonical import TINY

import spinejax as sj
from spinejax._solve.packed import assemble_batch

# The canonical configuration (tests/canonical.py: 8 axial / 6 bending modes, 11 saved
# times) over 20 ms at 20 G, long enough for the bending response and the wave reflections
# to develop: the shared controller's steps differ from each sample's own. rtol 1e-8, the
# default: the agreement below is the time integration's error.
OPTS = TINY.replace(duration="20 ms", rtol=1e-8, atol=1e-10)
CHANNELS = ("max_stress", "base_force", "head_force", "midspan_deflection", "midspan_stress_total")


def _batch(paper, scale):
    E, lam, y0 = (jnp.asarray(scale) * v for v in (paper.E, paper.lam_bar, paper.Y0))
    return eqx.tree_at(lambda p: (p.E, p.lam_bar, p.Y0), paper, (E, lam, y0))


def test_shared_stepping_matches_per_sample_solves(paper):
    # Each sample alone is integrated to rtol 1e-8 (time-integration error ~1e-6 of peak,
    # README); one controller over the batch takes steps no coarser than the worst sample
    # needs, so the two agree to that error: 2e-5 of each channel's peak is the bar (measured
    # 1.9e-8 for the stress, 1.0e-7 for the head force, 38 shared steps against each sample's
    # 29-38; 6e-7 for the stress at 16 / 8 modes and 41 saves, the settings before the
    # canonical ones). Properties spread by +-20 %, lam_bar included (per-sample axial
    # matrices).
    batch = _batch(paper, [0.8, 1.0, 1.2, 0.9])
    pulse = sj.constant(20.0)
    ref = sj.simulate_batch(batch, pulse, options=OPTS, stepping="per-sample")
    got = sj.simulate_batch(batch, pulse, options=OPTS, stepping="shared")
    # packs of 3 (chunk=3: two systems in turn, the second padded by repeating sample 3)
    packs = sj.simulate_batch(batch, pulse, options=OPTS, stepping="shared", chunk=3)
    assert packs.base_force.shape == ref.base_force.shape
    for g in (got, packs):
        assert np.all(np.asarray(g.ok)) and np.all(np.asarray(ref.ok))
        for ch in CHANNELS:
            a, b = np.asarray(getattr(g, ch)), np.asarray(getattr(ref, ch))
            peak = np.max(np.abs(b), axis=1, keepdims=True)
            assert np.max(np.abs(a - b) / peak) < 2e-5, ch
    # new property values of the same shapes reuse the program
    n0 = sj.compile_count()
    other = _batch(paper, [1.1, 0.95, 0.85, 1.05])
    sj.simulate_batch(other, pulse, options=OPTS, stepping="shared")
    assert sj.compile_count() == n0


@pytest.mark.verification  # shared-stepping and batch programs with a batched pulse
def test_a_non_finite_sample_does_not_touch_the_others(paper):
    # Sample 1's pulse is NaN: it is frozen and left out of the error norm, so it neither
    # stalls the controller nor poisons the others, which match their per-sample solves as
    # above; it is reported not ok.
    batch = _batch(paper, [0.9, 1.0, 1.1])
    pulses = sj.Constant(amplitude=jnp.array([20.0, jnp.nan, 15.0]) * sj.G0)
    got = sj.simulate_batch(batch, pulses, pulse_axis=0, options=OPTS, stepping="shared")
    ref = sj.simulate_batch(batch, pulses, pulse_axis=0, options=OPTS, stepping="per-sample")
    # and in packs of 2 (the pulses cut into packs with the properties; the second pack
    # is sample 3 and its copy): the NaN sample fails inside its pack, alone
    packs = sj.simulate_batch(batch, pulses, pulse_axis=0, options=OPTS, stepping="shared", chunk=2)
    for g in (got, packs):
        assert np.asarray(g.ok).tolist() == [True, False, True]
        for i in (0, 2):
            a, b = np.asarray(g.max_stress[i]), np.asarray(ref.max_stress[i])
            assert np.max(np.abs(a - b)) < 2e-5 * np.max(np.abs(b))


@pytest.mark.parametrize("varying", [("E", "Y0"), ("E", "lam_bar", "Y0")])
def test_matrices_stay_shared_unless_their_property_varies(paper, varying):
    # What makes the stages matrix-matrix products: a modal leaf gets a batch axis only when
    # it depends on a batched property. The bending matrix never does; the axial ones do
    # exactly when lam_bar (or L, r) varies. Every sample's system equals its own assembly.
    vals = {k: jnp.asarray([0.9, 1.1]) * getattr(paper, k) for k in varying}
    batch = eqx.tree_at(lambda p: [getattr(p, k) for k in vals], paper, list(vals.values()))
    modal, axes, _ = assemble_batch(batch, OPTS.config, None)
    assert axes.dpsi_xi is None and modal.dpsi_xi.ndim == 2
    assert (axes.dphi is None) == ("lam_bar" not in varying)
    assert axes.Yrest == 0 and axes.kb is None
    for i in range(2):
        one = paper.replace(**{k: v[i] for k, v in vals.items()})
        single = sj.assemble(one, OPTS.config)
        for name in ("dphi", "beta", "m", "b", "kb", "Yrest", "dy0", "wq"):
            leaf, ax = getattr(modal, name), getattr(axes, name)
            mine = leaf[i] if ax == 0 else leaf
            np.testing.assert_allclose(mine, getattr(single, name), rtol=1e-14, atol=1e-300)


def test_stepping_is_validated(paper):
    batch = _batch(paper, [0.9, 1.1])
    with pytest.raises(sj.OptionError, match="stepping"):
        sj.simulate_batch(batch, sj.constant(20.0), options=OPTS, stepping="lockstep")
    # 'auto': shared on a CPU unless a property that moves the axial matrices is batched
    cpu = jax.default_backend() == "cpu"
    assert sj.default_stepping(batch) == "per-sample"  # lam_bar varies
    E = jnp.linspace(0.8, 1.2, 16) * paper.E
    shared_lam = eqx.tree_at(lambda p: p.E, paper, E)
    assert sj.default_stepping(shared_lam) == ("shared" if cpu else "per-sample")
    small = eqx.tree_at(lambda p: p.E, paper, E[:4])  # below MIN_SHARED_BATCH: no gain
    assert sj.default_stepping(small) == "per-sample"
