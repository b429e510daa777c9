"""Differentiable observables for identification: wave speeds, resonances, statics.

Each observable maps ``Properties`` (SI) to a scalar in SI units and is differentiable in
every property (forward mode through the solves: diffrax.ForwardMode).
"""

from __future__ import annotations

import math

import diffrax as dfx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._errors import OptionError
from ._forcing import Constant
from ._linear import linear_modes
from ._properties import Properties
from ._solve import simulate

# name -> (unit kind, SI unit, description)
OBSERVABLES: dict[str, tuple[str, str, str]] = {
    "wave_speed": ("velocity", "m/s", "compressional wave speed c = sqrt(E/mu)"),
    "wave_speed_tof": (
        "velocity",
        "m/s",
        "apparent wave speed L / t_arrival from a simulated step at the base: arrival when the "
        "head force first reaches 5 % of M a",
    ),
    "axial_frequency": (
        "frequency",
        "Hz",
        "first axial resonance: the coupled linear mode with the largest effective mass for "
        "axial base excitation (the peak a seat-to-head transmissibility test shows)",
    ),
    "axial_frequency_rod": (
        "frequency",
        "Hz",
        "first axial frequency of the straight (uniaxial) rod with end mass, beta c / (2 pi L) "
        "with beta tan beta = 1/lam_bar: the uniaxial reading most literature values assume",
    ),
    "bending_frequency": ("frequency", "Hz", "first coupled linear mode that is mostly bending"),
    "E": ("pressure", "Pa", "Young's modulus (a static or quasi-static test)"),
    "EI": ("flexural_rigidity", "N*m**2", "flexural rigidity E A r^2 (moment-curvature test)"),
}


def wave_speed(props: Properties) -> Float[Array, ""]:
    """c = sqrt(E / mu) [m/s], mu = M / (lam_bar A L)."""
    return props.wave_speed


def time_of_flight(
    props: Properties, *, fraction: float = 0.05, n_axial: int = 32, n_save: int = 241
) -> Float[Array, ""]:
    """Arrival time [s] of the compression front at the head after a step of 1 G at the base
    (straight column, Y0 = 0, as a wave-speed test sees it): the first time the head force
    reaches ``fraction`` of M a, linearly interpolated between saved samples.

    For the exact straight rod the head force starts as 2 mu A c a (t - L/c), so the arrival
    is (L / c) (1 + fraction lam_bar / 2) to first order in the fraction."""
    p = props.replace(Y0=jnp.zeros_like(props.Y0))
    t_front = props.L / props.wave_speed
    # Save densely over 0 .. 1.6 L/c; the crossing is shortly after L/c.
    ts = jnp.linspace(0.0, 1.6, n_save) * t_front
    amp = 9.80665
    r = simulate(
        p,
        Constant(amplitude=amp),
        ts=ts,
        n_axial=n_axial,
        n_bending=1,
        rtol=1e-9,
        atol=1e-12,
        adjoint=dfx.ForwardMode(),
        throw=False,
    )
    F = r.head_force
    thr = fraction * props.M * amp
    above = F >= thr
    # index of the first sample at or above the threshold (argmax of a boolean is the first)
    i = jnp.maximum(jnp.argmax(above), 1)
    F0, F1 = F[i - 1], F[i]
    t0, t1 = ts[i - 1], ts[i]
    return t0 + (thr - F0) / (F1 - F0) * (t1 - t0)


def wave_speed_tof(props: Properties, **kw) -> Float[Array, ""]:
    """Apparent wave speed L / t_arrival [m/s] (see ``time_of_flight``)."""
    return props.L / time_of_flight(props, **kw)


def _mode_frequency(props: Properties, axial: bool, n_axial: int, n_bending: int, supports: str):
    modes = linear_modes(props, n_axial=n_axial, n_bending=n_bending, supports=supports)
    f = modes.frequencies
    if axial:
        # the dominant transmissibility peak (the selection is piecewise constant, so the
        # gradient is the selected mode's, exact away from a tie)
        return f[jnp.argmax(modes.effective_mass)]
    # frequencies are sorted ascending: the first mostly-bending one is the lowest
    return f[jnp.argmax(modes.axial_fraction <= 0.5)]


def axial_frequency(
    props: Properties, *, n_axial: int = 16, n_bending: int = 8, supports: str = "pinned"
) -> Float[Array, ""]:
    """First axial resonance [Hz] about the curved rest state: the coupled linear mode with
    the largest effective mass for axial base excitation."""
    return _mode_frequency(props, True, n_axial, n_bending, supports)


def bending_frequency(
    props: Properties, *, n_axial: int = 16, n_bending: int = 8, supports: str = "pinned"
) -> Float[Array, ""]:
    """First mostly-bending coupled linear frequency [Hz]."""
    return _mode_frequency(props, False, n_axial, n_bending, supports)


def evaluate(name: str, props: Properties, **kw) -> Float[Array, ""]:
    """Evaluate the scalar observable ``name`` (see ``OBSERVABLES``) in SI units."""
    if name == "wave_speed":
        return wave_speed(props)
    if name == "wave_speed_tof":
        return wave_speed_tof(props)
    if name == "axial_frequency":
        return axial_frequency(props, **kw)
    if name == "axial_frequency_rod":
        return props.axial_frequency()
    if name == "bending_frequency":
        return bending_frequency(props, **kw)
    if name == "E":
        return props.E
    if name == "EI":
        return props.EI
    raise OptionError(f"observable: got {name!r}, expected one of {sorted(OBSERVABLES)}")


_ = math
