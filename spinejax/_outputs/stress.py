"""Fibre stresses along the whole column: the span-wise maxima the injury criteria need.

The paper's injury mechanisms (its discussion of Kazarian) map onto three stresses of the
section at x, with the axial part sigma_a = P(x)/A (compression positive) and the bending
part sigma_b = E d (y'' - y0'') (positive on the convex, posterior fibre):

- compression fracture: the largest compressive fibre stress anywhere,
  max_x (sigma_a + |sigma_b|);
- anterior lip fracture: the concave (anterior) fibre in compression, max_x (sigma_a - sigma_b);
- hyperextension: the largest tensile fibre stress from bending, max_x (|sigma_b| - sigma_a)
  (tension positive; a negative value means no fibre is in tension anywhere).

The maxima are taken over ``n_field`` equally spaced stations and refined by the parabola
through the largest station and its two neighbours (value and location), which is exact for
a locally quadratic profile and makes the location continuous in time; both are
differentiable almost everywhere (the derivative of the refined maximum is the derivative
of the stress at the refined point). The error against a fine grid is stated and tested in
``tests/test_stress.py``.
"""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

# (channel, fibre) pairs computed here: name -> description for CHANNELS.
SPAN_CHANNELS: dict[str, str] = {
    "max_stress": "largest compressive fibre stress over the column (either fibre)",
    "max_stress_anterior": "largest compressive stress of the concave (anterior) fibre",
    "max_stress_posterior": "largest compressive stress of the convex (posterior) fibre",
    "max_tensile_stress": "largest tensile fibre stress over the column (tension > 0)",
}


def refined_max(
    f: Float[Array, "T X"], x: Float[Array, " X"]
) -> tuple[Float[Array, " T"], Float[Array, " T"]]:
    """Maximum over the last axis of samples ``f`` at equally spaced stations ``x`` and its
    location, refined by the parabola through the largest sample and its neighbours (kept at
    the station when it is an end point or the parabola is not concave)."""
    n = x.shape[0]
    h = x[1] - x[0]
    k = jnp.argmax(f, axis=-1)
    km = jnp.clip(k - 1, 0, n - 1)
    kp = jnp.clip(k + 1, 0, n - 1)
    take = lambda idx: jnp.take_along_axis(f, idx[:, None], axis=-1)[:, 0]  # noqa: E731
    f0, fm, fp = take(k), take(km), take(kp)
    curv = fm - 2.0 * f0 + fp
    interior = (k > 0) & (k < n - 1) & (curv < 0)
    safe = jnp.where(interior, curv, -1.0)
    shift = jnp.where(interior, 0.5 * (fm - fp) / safe, 0.0)  # in stations, |shift| <= 1/2
    value = f0 - 0.25 * (fm - fp) * shift
    return value, x[k] + shift * h


def span_maxima(
    sig_axial: Float[Array, "T X"], sig_bending: Float[Array, "T X"], x: Float[Array, " X"]
) -> dict[str, Float[Array, " T"]]:
    """The span-wise maxima of ``SPAN_CHANNELS`` and their locations (``<name>_x``, distance
    from the base [m]) at every saved time, from the axial part ``sig_axial`` [Pa] and the
    signed bending part ``sig_bending`` [Pa] (+ on the convex side) at stations ``x`` [m]."""
    bend = jnp.abs(sig_bending)
    profiles = {
        "max_stress": sig_axial + bend,
        "max_stress_anterior": sig_axial - sig_bending,
        "max_stress_posterior": sig_axial + sig_bending,
        "max_tensile_stress": bend - sig_axial,
    }
    out = {}
    for name, f in profiles.items():
        out[name], out[f"{name}_x"] = refined_max(f, x)
    return out
