"""Differentiable observables for identification: wave speeds, resonances, statics.

Each observable maps ``Properties`` (SI) to a scalar in SI units and is differentiable in
every property (forward mode through the solves: diffrax.ForwardMode). ``observe(name,
props)`` evaluates one by the name a data file uses (``OBSERVABLES``).
"""

from __future__ import annotations

import diffrax as dfx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._errors import OptionError
from ._inputs.forcing import Constant
from ._inputs.properties import Properties
from ._model.linear import linear_modes
from ._solve.options import SolveOptions
from ._solve.solve import simulate
from ._units import G0

#: Scalar observables a fit can use: name -> (unit kind, SI unit, description).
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

#: The discretisation of the modal observables and of a fit unless told otherwise: 16 axial
#: and 8 bending modes resolve the first coupled modes to well below the data's sigma.
FIT_OPTIONS = SolveOptions(n_axial=16, n_bending=8)

# The simulated wave-speed test: a straight column, 32 axial modes for a sharp front, one
# bending mode (none is excited), tight tolerances; n_save samples over 0 .. 1.6 L/c.
TOF_OPTIONS = SolveOptions(n_axial=32, n_bending=1, n_save=241, rtol=1e-9, atol=1e-12)


def wave_speed(props: Properties) -> Float[Array, ""]:
    """c = sqrt(E / mu) [m/s], mu = M / (lam_bar A L)."""
    return props.wave_speed


def time_of_flight(
    props: Properties, *, fraction: float = 0.05, options: SolveOptions = TOF_OPTIONS
) -> Float[Array, ""]:
    """Arrival time [s] of the compression front at the head after a step of 1 G at the base
    (straight column, Y0 = 0, as a wave-speed test sees it): the first time the head force
    reaches ``fraction`` of M a, linearly interpolated between saved samples.

    ``options``: the solve (``TOF_OPTIONS``: 32 axial modes, rtol 1e-9); its ``n_save``
    samples span 0 .. 1.6 L/c (its ``duration`` and ``ts`` are not used).

    For the exact straight rod the head force starts as 2 mu A c a (t - L/c), so the arrival
    is (L / c) (1 + fraction lam_bar / 2) to first order in the fraction."""
    p = props.replace(Y0=jnp.zeros_like(props.Y0))
    t_front = props.L / props.wave_speed
    # the crossing is shortly after L/c: 1.6 L/c holds it with room to spare
    ts = jnp.linspace(0.0, 1.6, options.n_save) * t_front
    r = simulate(
        p,
        Constant(amplitude=G0),
        options=options,
        ts=ts,
        adjoint=dfx.ForwardMode(),
        throw=False,
    )
    F = r.head_force
    thr = fraction * props.M * G0
    above = F >= thr
    # argmax of a boolean is the first sample at or above the threshold
    i = jnp.maximum(jnp.argmax(above), 1)
    F0, F1 = F[i - 1], F[i]
    t0, t1 = ts[i - 1], ts[i]
    return t0 + (thr - F0) / (F1 - F0) * (t1 - t0)


def wave_speed_tof(props: Properties, **kw) -> Float[Array, ""]:
    """Apparent wave speed L / t_arrival [m/s] (``kw`` as in ``time_of_flight``)."""
    return props.L / time_of_flight(props, **kw)


def _mode_frequency(props: Properties, axial: bool, options: SolveOptions):
    modes = linear_modes(
        props, n_axial=options.n_axial, n_bending=options.n_bending, supports=options.supports
    )
    f = modes.frequencies
    if axial:
        # the dominant transmissibility peak (the selection is piecewise constant, so the
        # gradient is the selected mode's, exact away from a tie)
        return f[jnp.argmax(modes.effective_mass)]
    # frequencies are sorted ascending: the first mostly-bending one is the lowest
    return f[jnp.argmax(modes.axial_fraction <= 0.5)]


def axial_frequency(props: Properties, *, options: SolveOptions = FIT_OPTIONS) -> Float[Array, ""]:
    """First axial resonance [Hz] about the curved rest state: the coupled linear mode with
    the largest effective mass for axial base excitation. ``options`` gives the mode counts
    and supports (default ``FIT_OPTIONS``: 16 axial, 8 bending, pinned)."""
    return _mode_frequency(props, True, options)


def bending_frequency(
    props: Properties, *, options: SolveOptions = FIT_OPTIONS
) -> Float[Array, ""]:
    """First mostly-bending coupled linear frequency [Hz] (``options`` as in
    ``axial_frequency``)."""
    return _mode_frequency(props, False, options)


def observe(
    name: str, props: Properties, *, options: SolveOptions = FIT_OPTIONS
) -> Float[Array, ""]:
    """The scalar observable ``name`` (a key of ``OBSERVABLES``) of ``props``, in SI units.

    ``options`` sets the discretisation of the modal observables (``axial_frequency``,
    ``bending_frequency``); the simulated wave-speed test keeps its own (``TOF_OPTIONS``),
    the others are closed forms. Raises ``OptionError`` for an unknown name."""
    if name == "wave_speed":
        return wave_speed(props)
    if name == "wave_speed_tof":
        return wave_speed_tof(props)
    if name == "axial_frequency":
        return axial_frequency(props, options=options)
    if name == "axial_frequency_rod":
        return props.axial_frequency()
    if name == "bending_frequency":
        return bending_frequency(props, options=options)
    if name == "E":
        return props.E
    if name == "EI":
        return props.EI
    raise OptionError(f"observable: got {name!r}, expected one of {sorted(OBSERVABLES)}")
