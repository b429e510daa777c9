"""What a solve returns: the output channels, their units, and the ``Response`` pytree."""

from __future__ import annotations

import math
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .._errors import OptionError
from .._units import UNIT_SYSTEMS

# Moderate-rotation (von Karman) validity limits used for the flags. At a slope of 0.5 rad
# the stretching term y'^2/2 overstates the exact 1 - cos(theta) by 2 % and tan(theta)
# differs from theta by 9 % (the paper's own rest shape starts at 0.35 rad). 10 % axial strain
# is where the linear strain measure u' misstates the Green strain by 5 % and linear
# elasticity of disc tissue is no longer a fair reading (the paper's 20 G case reaches 9 %).
#: Largest slope |y'| [rad] within the moderate-rotation theory (``Response.valid``).
SLOPE_LIMIT = 0.5
#: Largest |axial strain| [-] within the linear strain measure (``Response.valid``).
STRAIN_LIMIT = 0.10
# The exact kinematics (the planar elastica) has no slope expansion to break down, but it
# still stops describing a spine: past a quarter turn of the tangent somewhere on the
# column (|theta| > pi/2) the column doubles back towards the seat. The chain has no
# self-contact and no contact with the seat or the torso, so from there on it folds through
# itself or through the seat pan (the head below the seat: a shortening beyond the column's
# length), states no spine can take. While |theta| <= pi/2 everywhere the column's height
# grows monotonically along its length: the head stays above the base and the chain cannot
# cross itself. (A ligamentous spine reaches its flexion limit well before a quarter turn
# of its tangent; results near this limit are the elastica's, not a spine's.)
#: Largest tangent angle |theta| [rad] of the exact kinematics (``Response.valid``): a
#: quarter turn, past which the column folds back towards the seat.
FOLD_LIMIT = math.pi / 2

#: Output channels of a solve: name -> (physical kind for units, description); each is a
#: ``Response`` field. The CSV column is the name plus the unit suffix of the chosen system
#: (``Response.columns``; 'rad' channels end in '_rad', 'strain' ones have no suffix).
CHANNELS: dict[str, tuple[str, str]] = {
    "midspan_deflection": ("length", "lateral deflection at mid-span, y - y0 (growth of the bow)"),
    "midspan_offset": ("length", "total lateral offset y at mid-span"),
    "head_displacement": ("length", "axial displacement of the head end u(L) (inertial)"),
    "base_displacement": ("length", "axial displacement of the column's base U_b"),
    "axial_shortening": ("length", "U_b - u(L): shortening of the column (compression > 0)"),
    "base_force": ("force", "axial force at the base P(0), compression > 0 (momentum balance)"),
    "seat_force": (
        "force",
        "force on the seat pan, compression > 0: the cushion's k_c (U_s - U_b) + c_c (V_s - "
        "V_b) (seat='cushion'); the base force P(0) (rigid seat)",
    ),
    "cushion_compression": (
        "length",
        "compression of the seat cushion U_s - U_b (seat='cushion'; 0 for the rigid seat)",
    ),
    "cushion_travel": (
        "ratio",
        "cushion compression over its stroke, (U_s - U_b) / cushion_stroke (seat='cushion'; "
        "past 1 the cushion has bottomed out, which the model does not represent: outside "
        "its range; 0 for the rigid seat)",
    ),
    "head_force": (
        "force",
        "axial force at the head, M u_tt(L) (end-mass condition; with head_offset e, M times "
        "the mass centre's axial acceleration u_tt(L) - e y_tt'(L))",
    ),
    "midspan_force": ("force", "axial force at mid-span (momentum balance of the upper half)"),
    "midspan_moment": (
        "moment",
        "bending moment EI (y'' - y0'') at mid-span (with the head's end moment recovered)",
    ),
    "midspan_stress_axial": ("stress", "axial part of the mid-span fibre stress P/A"),
    "midspan_stress_bending": ("stress", "bending part |M_b| d / I at the more compressed fibre"),
    "midspan_stress_anterior": ("stress", "compressive stress of the concave (anterior) fibre"),
    "midspan_stress_posterior": ("stress", "compressive stress of the convex (posterior) fibre"),
    "midspan_stress_total": ("stress", "maximum compressive fibre stress at mid-span"),
    "kinetic_energy": (
        "energy",
        "kinetic energy of column and end mass (inertial frame; + the base mass's, cushion)",
    ),
    "strain_energy": (
        "energy",
        "axial + bending strain energy (SLS: free energy), + the restraint's and the "
        "cushion's springs",
    ),
    "base_work": (
        "energy",
        "work done on the column by the base, int P(0) v_b dt (seat='cushion': by the seat "
        "pan on cushion, base mass and column, int F_c V_s dt)",
    ),
    "dissipated_energy": (
        "energy",
        "energy dissipated by damping (viscoelastic models: integrated along; elastic: "
        "base_work - kinetic - strain, the modal damping's share)",
    ),
    "max_slope": (
        "rad",
        "maximum slope over the column: |y'(x)| (moderate rotation), the tangent's angle "
        "|theta| (kinematics='exact')",
    ),
    "max_strain": ("strain", "maximum |axial strain| over the column"),
    # The column's critical section (spinejax/_outputs/stress.py): each maximum over the span and
    # where it is, at every saved time.
    "max_stress": ("stress", "largest compressive fibre stress over the column (either fibre)"),
    "max_stress_x": ("length", "where max_stress is: distance from the base"),
    "max_stress_anterior": ("stress", "largest compressive stress of the anterior (concave) fibre"),
    "max_stress_anterior_x": ("length", "where max_stress_anterior is: distance from the base"),
    "max_stress_posterior": (
        "stress",
        "largest compressive stress of the posterior (convex) fibre",
    ),
    "max_stress_posterior_x": ("length", "where max_stress_posterior is: distance from the base"),
    "max_tensile_stress": ("stress", "largest tensile fibre stress (tension > 0; < 0: none)"),
    "max_tensile_stress_x": ("length", "where max_tensile_stress is: distance from the base"),
    "base_accel": (
        "accel",
        "the input pulse a(t): the base's acceleration (rigid seat), the seat pan's (cushion)",
    ),
}


class Response(eqx.Module):
    """Dimensional (SI) time histories at the saved times; every channel has shape (T,)
    (or (batch, T) from the batched path). Compression positive for forces and stresses.

    ``fields_x`` [m] (X,), ``deflection_field`` (T, X) [m] (y - y0), ``force_field``
    (T, X) [N] and ``stress_field`` (T, X) [Pa] (largest compressive fibre stress of the
    section, either fibre) are filled when ``fields=True``; ``result`` is diffrax's result code
    (0 = success) and ``ok`` says the solve succeeded and stayed finite. ``axial_coords`` and
    ``bending_coords`` are the modal coordinates W, Y (moderate rotation) or the nodes'
    displacements per r (``kinematics='exact'``, see ``_solve.exact.solve_exact``);
    ``kinematics`` says which model made the response.
    """

    t: Float[Array, " T"]
    midspan_deflection: Float[Array, " T"]
    midspan_offset: Float[Array, " T"]
    head_displacement: Float[Array, " T"]
    base_displacement: Float[Array, " T"]
    axial_shortening: Float[Array, " T"]
    base_force: Float[Array, " T"]
    seat_force: Float[Array, " T"]
    cushion_compression: Float[Array, " T"]
    cushion_travel: Float[Array, " T"]
    head_force: Float[Array, " T"]
    midspan_force: Float[Array, " T"]
    midspan_moment: Float[Array, " T"]
    midspan_stress_axial: Float[Array, " T"]
    midspan_stress_bending: Float[Array, " T"]
    midspan_stress_anterior: Float[Array, " T"]
    midspan_stress_posterior: Float[Array, " T"]
    midspan_stress_total: Float[Array, " T"]
    kinetic_energy: Float[Array, " T"]
    strain_energy: Float[Array, " T"]
    base_work: Float[Array, " T"]
    dissipated_energy: Float[Array, " T"]
    max_slope: Float[Array, " T"]
    max_strain: Float[Array, " T"]
    max_stress: Float[Array, " T"]
    max_stress_x: Float[Array, " T"]
    max_stress_anterior: Float[Array, " T"]
    max_stress_anterior_x: Float[Array, " T"]
    max_stress_posterior: Float[Array, " T"]
    max_stress_posterior_x: Float[Array, " T"]
    max_tensile_stress: Float[Array, " T"]
    max_tensile_stress_x: Float[Array, " T"]
    base_accel: Float[Array, " T"]
    axial_coords: Float[Array, "T na"]
    bending_coords: Float[Array, "T nb"]
    fields_x: Float[Array, " X"] | None
    deflection_field: Float[Array, "T X"] | None
    force_field: Float[Array, "T X"] | None
    stress_field: Float[Array, "T X"] | None
    result: Int[Array, ""]
    num_steps: Int[Array, ""]
    ok: Any
    kinematics: str = eqx.field(static=True, default="moderate")

    @property
    def slope_limit(self) -> float:
        """The slope [rad] past which this response leaves its theory: ``SLOPE_LIMIT``
        (|y'| = 0.5 rad) for the moderate-rotation model, ``FOLD_LIMIT`` (|theta| = pi/2,
        where the column starts to fold back towards the seat) for ``kinematics='exact'``."""
        return SLOPE_LIMIT if self.kinematics == "moderate" else FOLD_LIMIT

    @property
    def within_limits(self):
        """Pointwise, at each saved time (shape (T,) or (batch, T)): the slope within
        ``slope_limit`` and the axial strain within ``STRAIN_LIMIT`` at that time alone. A
        state can come back within the limits after leaving them; its history has not, so
        this is not validity: use ``valid``. With a seat cushion the limits include its
        stroke (``cushion_travel`` <= 1: the model's cushion never bottoms out)."""
        return (
            (self.max_slope <= self.slope_limit)
            & (self.max_strain <= STRAIN_LIMIT)
            & (self.cushion_travel <= 1.0)
        )

    @property
    def valid(self):
        """In the theory at each saved time (shape (T,) or (batch, T)): within the limits
        (``within_limits``) at that time and at every earlier saved time. The one notion of
        validity: the CSV's ``valid`` column, summary.json's peaks and flags, the figures'
        shading, Monte Carlo censoring and the fits' ``valid_only`` all read it. Once the
        state leaves the theory (or a solve fails: NaN is not within the limits) every later
        time is outside it, even where the slope comes back under its limit: what follows
        an invalid state is not the theory's prediction."""
        inside = self.within_limits
        return jnp.cumprod(jnp.asarray(inside, jnp.int32), axis=-1).astype(bool)

    def columns(self, units: str = "si") -> dict[str, np.ndarray]:
        """The CSV columns: ``t_ms`` then every channel with its unit suffix, in ``units``
        ('si' or 'imperial', either case)."""
        units = units.lower() if isinstance(units, str) else units
        if units not in UNIT_SYSTEMS:
            raise OptionError(f"units: got {units!r}, expected one of {sorted(UNIT_SYSTEMS)}")
        sysu = UNIT_SYSTEMS[units]
        out = {"t_ms": np.asarray(self.t) * 1e3}
        for name, (kind, _) in CHANNELS.items():
            v = np.asarray(getattr(self, name))
            if kind in sysu:
                suffix, scale = sysu[kind]
                out[f"{name}_{suffix}"] = v * scale
            elif kind == "rad":
                out[f"{name}_rad"] = v
            else:
                out[name] = v
        return out

    def to_dataframe(self, units: str = "si") -> Any:
        """A pandas DataFrame of ``columns(units)``: one row per saved time, the columns
        named with their unit suffix (``t_ms``, ``midspan_deflection_m``, ...), as the CLI's
        timeseries.csv. A batch (channels (B, T)) gives B * T rows with a ``sample``
        column first."""
        import pandas as pd

        cols = self.columns(units)
        t = cols["t_ms"]
        first = np.asarray(self.midspan_deflection)
        if first.ndim == 1:
            return pd.DataFrame(cols)
        b, n = first.shape
        flat = {"sample": np.repeat(np.arange(b), n)}
        flat["t_ms"] = np.tile(t, b) if t.ndim == 1 else t.reshape(-1)
        flat.update({k: np.asarray(v).reshape(-1) for k, v in cols.items() if k != "t_ms"})
        return pd.DataFrame(flat)
