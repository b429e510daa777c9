"""Material and geometric properties of the curved spinal column (dimensional, SI)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

import equinox as eqx
import jax
import jax.core
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._basis import axial_roots
from .._errors import PropertyError, UnitError
from .._units import from_text, in_user_unit, user_value
from .plausible import warn_implausible


def _si(name: str) -> Callable[[Any], Array]:
    """The converter of property field ``name``: the API's unit rule (``user_value``): a
    unit string (``'7428 psi'``) or a pint Quantity is converted to SI for the field's unit
    kind; arrays are SI (what jit, grad and vmap pass); a bare Python number is refused for
    a dimensional field (``E=7428``: psi or Pa?), except zero."""

    def convert(v: Any) -> Array:
        return jnp.asarray(user_value(v, name, PROPERTY_FIELDS[name][0]))

    return convert


#: The properties of the column: name -> (unit kind, description), in field order; the
#: unit kind is what a quantity given for it must convert to (``to_si``), e.g. 'pressure'.
PROPERTY_FIELDS: dict[str, tuple[str, str]] = {
    "E": ("pressure", "instantaneous Young's modulus"),
    "A": ("area", "effective cross-sectional area"),
    "r": ("length", "radius of gyration about the bending axis (I = A r^2)"),
    "L": ("length", "effective spinal length L-bar (L4 to cervical)"),
    "Y0": ("length", "eccentricity: mid-span amplitude of the initial curvature"),
    "M": ("mass", "head and upper-torso mass at the top of the column"),
    "lam_bar": ("dimensionless", "mass ratio lambda-bar = M / (mu A L-bar)"),
    "d": ("length", "distance from the neutral axis to the extreme fibre"),
    "zeta_axial": ("dimensionless", "modal damping ratio of the axial modes (paper: 0)"),
    "zeta_bending": ("dimensionless", "modal damping ratio of the bending modes (paper: 0)"),
    "rotary_inertia": (
        "dimensionless",
        "rotary-inertia factor omega^2 of the bending equation (paper: 0; 1: the section's own)",
    ),
    "kv_tau": ("time", "Kelvin-Voigt retardation time eta/E (material='kelvin_voigt')"),
    "sls_tau": ("time", "standard-linear-solid relaxation time (material='sls')"),
    "sls_ratio": ("dimensionless", "standard linear solid: long-term / instantaneous modulus"),
    "head_offset": (
        "length",
        "head-torso mass centre's lateral offset from the column's top (+: the bow's side)",
    ),
    "head_inertia": (
        "moment_of_inertia",
        "head-torso mass's moment of inertia about its centre, in the bending plane",
    ),
    "restraint_stiffness": (
        "stiffness_per_length",
        "lateral restraint (harness) stiffness per unit length of column (paper: 0)",
    ),
    "restraint_damping": (
        "damping_per_length",
        "lateral restraint (harness) damping per unit length of column (paper: 0)",
    ),
    "cushion_stiffness": ("stiffness", "seat cushion spring stiffness (seat='cushion')"),
    "cushion_damping": ("damping", "seat cushion damper (seat='cushion')"),
    "base_mass": ("mass", "pelvis / lower-torso mass on the cushion (seat='cushion')"),
    "cushion_stroke": (
        "length",
        "seat cushion's usable stroke before it bottoms out (seat='cushion'; default 50 mm)",
    ),
}

# Aliases users are likely to type.
PROPERTY_ALIASES = {
    "lambda_bar": "lam_bar",
    "lambda": "lam_bar",
    "length": "L",
    "Lbar": "L",
    "eccentricity": "Y0",
    "modulus": "E",
    "area": "A",
    "mass": "M",
}

# The paper's Table (inch-pound-second) as given; converted exactly to SI below.
PAPER_1970 = {
    "E": "10000 psi",
    "A": "1.8 in**2",
    "r": "0.527 in",
    "L": "18 in",
    "Y0": "2 in",
    "M": "0.055 lbf*s**2/in",
    "lam_bar": 0.33,
}


class Properties(eqx.Module):
    """Properties of the curved spinal column, in SI units.

    Every field is a JAX array (a pytree leaf), so new values never recompile and
    every field can be differentiated or vmapped over.

    Fields (SI):
        E: Young's modulus [Pa]
        A: cross-sectional area [m^2]
        r: radius of gyration [m]; I = A r^2
        L: length L-bar [m]
        Y0: eccentricity Y-bar_0 [m]: the mid-span offset of the stress-free shape
        M: end (head + upper torso) mass [kg]
        lam_bar: mass ratio M / (mu A L) [-]; the column density mu is derived from it
        d: extreme-fibre distance [m] (default sqrt(3) r, a solid rectangle of the same A and r;
           the paper does not state d)
        zeta_axial, zeta_bending: modal damping ratios [-] (default 0, as in the paper)
        rotary_inertia: omega^2 [-], the factor of the rotary-inertia term
            -omega^2 (y_tt')' of the bending equation, the paper's "omega^2 y_xtt" (in
            units of r, 1 is the Rayleigh beam of the section itself, rho I = rho A r^2;
            default 0, the paper's model). Diagonal for pinned ends, always on.
        kv_tau: Kelvin-Voigt retardation time eta / E [s] (sigma = E (eps + kv_tau eps_t),
            axial strain and curvature alike); read only with ``material='kelvin_voigt'``.
        sls_tau, sls_ratio: standard linear solid (Zener): relaxation time at constant
            strain [s] and E_inf / E [-] in (0, 1]; E stays the instantaneous modulus, the
            relaxation modulus is E (sls_ratio + (1 - sls_ratio) exp(-t / sls_tau)); read
            only with ``material='sls'``, which needs sls_tau > 0.
        head_offset: e [m], the lateral offset of the head/upper-torso mass centre from the
            column's top, in the plane of the initial curvature, positive on the side of the
            bow (+y, where y0 > 0: the convex, posterior side of the paper's column; a mass
            centre forward of the spine is e < 0). Under +Gz the mass's inertia puts the
            moment lam e (a + u_tt(L) - e theta_tt) on the top (theta = y'(L)); default 0,
            the paper's model. Acts with pinned ends only (a clamped top reacts the moment).
        head_inertia: J [kg m^2] >= 0, the mass's moment of inertia about its own centre
            for rotation in the bending plane (with the top's rotation theta); default 0.
        restraint_stiffness, restraint_damping: a lateral restraint (harness, seat back)
            distributed uniformly along the column, q(x, t) = -k_r (y - y0) - c_r y_t:
            k_r [N/m^2] (force per unit length per unit lateral displacement) and c_r
            [N s/m^2]; default 0 (the paper's free column), always on.
        cushion_stiffness, cushion_damping, base_mass: the seat cushion, a spring k_c [N/m]
            and damper c_c [N s/m] in series between the seat pan (which moves with the
            input pulse) and the column's base, which carries the base mass m_p [kg] (pelvis
            and lower torso); read only with ``seat='cushion'``, which needs k_c > 0 and
            m_p > 0 (defaults 0: the rigid seat of the paper; docs/refinements.md gives
            plausible values).
        cushion_stroke: the cushion's usable stroke [m] (default 0.05, about 2 in: a seat
            cushion's thickness; give the measured one). The cushion is linear and never
            bottoms out in the model, so a compression beyond its stroke is outside the
            model: ``Response.valid`` ends there (channel ``cushion_travel``, compression
            over stroke, past 1). Read only with ``seat='cushion'``.

    Non-dimensionalisation (paper's list of symbols): length r, time r/c with c = sqrt(E/mu),
    force A E, acceleration c^2/r; L = L-bar/r, lambda = M/(mu A r) = lam_bar L.
    """

    E: Float[Array, ""] = eqx.field(converter=_si("E"))
    A: Float[Array, ""] = eqx.field(converter=_si("A"))
    r: Float[Array, ""] = eqx.field(converter=_si("r"))
    L: Float[Array, ""] = eqx.field(converter=_si("L"))
    Y0: Float[Array, ""] = eqx.field(converter=_si("Y0"))
    M: Float[Array, ""] = eqx.field(converter=_si("M"))
    lam_bar: Float[Array, ""] = eqx.field(converter=_si("lam_bar"))
    d: Float[Array, ""] = eqx.field(converter=_si("d"))
    zeta_axial: Float[Array, ""] = eqx.field(converter=_si("zeta_axial"), default=0.0)
    zeta_bending: Float[Array, ""] = eqx.field(converter=_si("zeta_bending"), default=0.0)
    rotary_inertia: Float[Array, ""] = eqx.field(converter=_si("rotary_inertia"), default=0.0)
    kv_tau: Float[Array, ""] = eqx.field(converter=_si("kv_tau"), default=0.0)
    sls_tau: Float[Array, ""] = eqx.field(converter=_si("sls_tau"), default=0.0)
    sls_ratio: Float[Array, ""] = eqx.field(converter=_si("sls_ratio"), default=1.0)
    head_offset: Float[Array, ""] = eqx.field(converter=_si("head_offset"), default=0.0)
    head_inertia: Float[Array, ""] = eqx.field(converter=_si("head_inertia"), default=0.0)
    restraint_stiffness: Float[Array, ""] = eqx.field(
        converter=_si("restraint_stiffness"), default=0.0
    )
    restraint_damping: Float[Array, ""] = eqx.field(converter=_si("restraint_damping"), default=0.0)
    cushion_stiffness: Float[Array, ""] = eqx.field(converter=_si("cushion_stiffness"), default=0.0)
    cushion_damping: Float[Array, ""] = eqx.field(converter=_si("cushion_damping"), default=0.0)
    base_mass: Float[Array, ""] = eqx.field(converter=_si("base_mass"), default=0.0)
    cushion_stroke: Float[Array, ""] = eqx.field(
        converter=_si("cushion_stroke"), default=np.float64(0.05)
    )

    def __repr__(self) -> str:
        # values, not equinox's array shapes: the column's eight constants, then the
        # refinements that are set (non-default)
        parts = []
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, jax.core.Tracer):
                parts.append(f"{f.name}=traced{list(np.shape(v))}")
                continue
            if not hasattr(v, "shape") and not isinstance(v, float | int):
                parts.append(f"{f.name}={v!r}")  # a pytree's other half (None, a spec, ...)
                continue
            if np.ndim(v):
                a = np.asarray(v, dtype=float)
                shown = f"{a.min():.6g}..{a.max():.6g}{property_unit(f.name)}"
                parts.append(f"{f.name}=[{shown}]{list(a.shape)}")
                continue
            x = float(v)
            if f.default is not dataclasses.MISSING and x == f.default:
                continue
            parts.append(f"{f.name}={x:.6g}{property_unit(f.name)}")
        return f"Properties({', '.join(parts)})"

    def __check_init__(self):
        # every construction path with concrete values (the constructor, ``create``,
        # ``paper_1970``) meets the same checks; ``replace`` calls them too (tree_at does
        # not construct). Traced values are checked by the solve, which reports per sample.
        validate(self)

    # ---- derived quantities (all differentiable) ----
    @property
    def mu(self) -> Float[Array, ""]:
        """Column mass density mu = M / (lam_bar A L) [kg/m^3]."""
        return self.M / (self.lam_bar * self.A * self.L)

    @property
    def wave_speed(self) -> Float[Array, ""]:
        """Compressional wave speed c = sqrt(E/mu) [m/s]."""
        return jnp.sqrt(self.E / self.mu)

    @property
    def EI(self) -> Float[Array, ""]:
        """Flexural rigidity E A r^2 [N m^2]."""
        return self.E * self.A * self.r**2

    @property
    def time_unit(self) -> Float[Array, ""]:
        """r / c [s]."""
        return self.r / self.wave_speed

    @property
    def accel_unit(self) -> Float[Array, ""]:
        """c^2 / r [m/s^2]."""
        return self.wave_speed**2 / self.r

    @property
    def force_unit(self) -> Float[Array, ""]:
        """A E [N]."""
        return self.A * self.E

    @property
    def L_nd(self) -> Float[Array, ""]:
        return self.L / self.r

    @property
    def lam_nd(self) -> Float[Array, ""]:
        """lambda = M/(mu A r) = lam_bar L/r."""
        return self.lam_bar * self.L / self.r

    @property
    def Y0_nd(self) -> Float[Array, ""]:
        return self.Y0 / self.r

    @property
    def head_offset_nd(self) -> Float[Array, ""]:
        """e / r."""
        return self.head_offset / self.r

    @property
    def head_inertia_nd(self) -> Float[Array, ""]:
        """J / (mu A r^3) (mass unit mu A r, length unit r)."""
        return self.head_inertia / (self.mu * self.A * self.r**3)

    @property
    def euler_load(self) -> Float[Array, ""]:
        """Pinned-pinned Euler load pi^2 EI / L^2 [N]."""
        return math.pi**2 * self.EI / self.L**2

    def lumped_axial_frequency(self) -> Float[Array, ""]:
        """sqrt(k/m)/(2 pi) with k = EA/L and m = M + mu A L / 2 [Hz]: the 13.5 Hz of the paper."""
        k = self.E * self.A / self.L
        m = self.M + 0.5 * self.mu * self.A * self.L
        return jnp.sqrt(k / m) / (2 * math.pi)

    def axial_frequency(self) -> Float[Array, ""]:
        """First axial frequency of the straight rod with end mass [Hz]:
        beta tan beta = 1/lam_bar, f = beta c / (2 pi L)."""
        beta = axial_roots(self.lam_bar, 1)[0]
        return beta * self.wave_speed / (2 * math.pi * self.L)

    # ---- constructors ----
    @classmethod
    def create(cls, **quantities: Any) -> Properties:
        """Build from quantities with units (pint Quantities or strings such as
        ``'10000 psi'``; arrays are SI, a bare Python number for a dimensional property is
        refused: the API's unit rule, ``user_value``). Give ``lam_bar`` or the density
        ``mu`` (one is derived from the other); ``d`` defaults to sqrt(3) r.

        Raises ``PropertyError`` (a ValueError) naming the field for unknown names or
        values that are zero, negative, non-finite or outside the model's assumptions, and
        ``UnitError`` for bad units.
        """
        q = {PROPERTY_ALIASES.get(k, k): v for k, v in quantities.items()}
        unknown = set(q) - set(PROPERTY_FIELDS) - {"mu"}
        if unknown:
            raise PropertyError(
                f"unknown property {sorted(unknown)}; expected one of "
                f"{sorted(PROPERTY_FIELDS) + ['mu']}"
            )
        vals = {k: user_value(v, k, PROPERTY_FIELDS[k][0]) for k, v in q.items() if k != "mu"}
        if "mu" in q:
            mu = user_value(q["mu"], "mu", "density")
            if "lam_bar" in vals:
                raise PropertyError("give either lam_bar or mu, not both (one is derived)")
            for need in ("M", "A", "L"):
                if need not in vals:
                    raise PropertyError(f"mu given: {need} is needed to derive lam_bar")
            if not mu > 0:
                raise PropertyError(f"mu: got {mu} kg/m^3, expected a positive density")
            vals["lam_bar"] = vals["M"] / (mu * vals["A"] * vals["L"])
        missing = {"E", "A", "r", "L", "Y0", "M", "lam_bar"} - set(vals)
        if missing:
            raise PropertyError(f"missing properties {sorted(missing)}")
        vals.setdefault("d", math.sqrt(3.0) * np.asarray(vals["r"]))
        check_properties(vals, written=q)  # first: its message speaks the user's units
        return cls(**vals)

    @classmethod
    def paper_1970(cls, **overrides: Any) -> Properties:
        """The paper's compromise constants (E = 10,000 psi, A = 1.8 in^2, r = 0.527 in,
        L = 18 in, Y0 = 2 in, M = 0.055 lb s^2/in, lam_bar = 0.33), optionally overridden."""
        q = dict(PAPER_1970)
        q.update({PROPERTY_ALIASES.get(k, k): v for k, v in overrides.items()})
        if "mu" in q:
            q.pop("lam_bar", None)
        return cls.create(**q)

    def replace(self, **values: Any) -> Properties:
        """A copy with some fields replaced: quantities with units (``'2 in'``, a pint
        Quantity) or arrays in SI (what traced code passes); a bare Python number is refused
        for a dimensional field (the unit rule, ``user_value``), zero excepted."""
        new = {}
        for k, v in values.items():
            k = PROPERTY_ALIASES.get(k, k)
            if k not in PROPERTY_FIELDS:
                raise PropertyError(
                    f"unknown property {k!r}; expected one of {sorted(PROPERTY_FIELDS)}"
                )
            new[k] = user_value(v, k, PROPERTY_FIELDS[k][0])
        out = eqx.tree_at(
            lambda p: [getattr(p, k) for k in new], self, [jnp.asarray(v) for v in new.values()]
        )
        validate(out)
        return out

    def as_dict(self) -> dict[str, float]:
        """Plain floats in SI, for JSON output (concrete values only)."""
        return {k: float(getattr(self, k)) for k in PROPERTY_FIELDS}


# The physical range of each property: (low, high, low included, high included, expected).
# The one statement of these rules: single runs (``validate``), sample batches (Monte Carlo,
# sensitivity) and distribution supports (uncertainty specs) all read it.
_POSITIVE = (0.0, math.inf, False, False, "a positive value")
PROPERTY_RANGES: dict[str, tuple[float, float, bool, bool, str]] = {
    **{k: _POSITIVE for k in PROPERTY_FIELDS},
    "mu": _POSITIVE,
    "Y0": (
        0.0,
        math.inf,
        True,
        False,
        "a non-negative eccentricity (the sign of the curvature is set by the shape, not by Y0)",
    ),
    "zeta_axial": (0.0, 1.0, True, False, "a damping ratio in [0, 1)"),
    "zeta_bending": (0.0, 1.0, True, False, "a damping ratio in [0, 1)"),
    "rotary_inertia": (0.0, math.inf, True, False, "a non-negative rotary-inertia factor"),
    "kv_tau": (0.0, math.inf, True, False, "a non-negative retardation time"),
    "sls_tau": (0.0, math.inf, True, False, "a non-negative relaxation time"),
    "sls_ratio": (0.0, 1.0, False, True, "a modulus ratio E_inf / E in (0, 1]"),
    "head_offset": (-math.inf, math.inf, False, False, "a finite offset (either sign)"),
    "head_inertia": (0.0, math.inf, True, False, "a non-negative moment of inertia"),
    "restraint_stiffness": (0.0, math.inf, True, False, "a non-negative restraint stiffness"),
    "restraint_damping": (0.0, math.inf, True, False, "a non-negative restraint damping"),
    "cushion_stiffness": (0.0, math.inf, True, False, "a non-negative cushion stiffness"),
    "cushion_damping": (0.0, math.inf, True, False, "a non-negative cushion damping"),
    "base_mass": (0.0, math.inf, True, False, "a non-negative base mass"),
}
# The moderate-rotation theory needs small initial slopes: pi Y0 / L is the half-sine's
# maximum slope; 0.5 rad is where tan and its small-angle form differ by 15 %.
MAX_INITIAL_SLOPE = 0.5
_SI_UNIT = {
    "pressure": "Pa",
    "area": "m^2",
    "length": "m",
    "mass": "kg",
    "density": "kg/m^3",
    "time": "s",
    "moment_of_inertia": "kg m^2",
    "stiffness": "N/m",
    "damping": "N s/m",
    "stiffness_per_length": "N/m^2",
    "damping_per_length": "N s/m^2",
}


def _kind(name: str) -> str:
    """The unit kind of property ``name`` ('density' for ``mu``)."""
    return "density" if name == "mu" else PROPERTY_FIELDS.get(name, ("dimensionless",))[0]


def property_unit(name: str) -> str:
    """' <SI unit>' of property ``name`` (a leading space), '' when dimensionless."""
    u = _SI_UNIT.get(_kind(name), "")
    return f" {u}" if u else ""


def _shown(v: np.ndarray, mask: np.ndarray) -> str:
    bad = v[mask] if v.ndim else v
    if v.ndim == 0:
        return f"{float(v):.6g}"
    return f"{int(mask.sum())} of {mask.size} samples (e.g. {float(bad.flat[0]):.6g})"


def in_range(name: str, v: Any) -> np.ndarray:
    """Elementwise: whether value(s) ``v`` (SI) of property ``name`` lie in its range."""
    lo, hi, lo_in, hi_in, _ = PROPERTY_RANGES[name]
    v = np.asarray(v, dtype=float)
    return np.isfinite(v) & ((v > lo) | (lo_in & (v == lo))) & ((v < hi) | (hi_in & (v == hi)))


def check_properties(
    values: Mapping[str, Any] | Properties,
    *,
    prefix: str = "",
    error: type[Exception] = PropertyError,
    written: Mapping[str, Any] | None = None,
) -> None:
    """Raise ``error`` naming the field when any value is non-physical.

    ``values``: a ``Properties``, or property name -> SI value(s), each a scalar or an
    array of samples (all of one shape); the names a mapping lacks are not checked.
    Vectorised: the same rules for a single run and a batch of 10^5 samples. Besides each
    property's range, the joint limits pi Y0 / L <= 0.5 (initial slope, moderate-rotation
    theory) and r < L (slender column).
    ``prefix`` is put before the field name in the message (e.g. ``'properties.'``);
    ``written`` (name -> the value as the user wrote it, e.g. ``'4.5 in'``) makes the
    message show single values in the user's unit.
    """
    if isinstance(values, Properties):
        values = {k: getattr(values, k) for k in PROPERTY_FIELDS}
    written = written or {}

    def shown(k: str, v: np.ndarray, mask: np.ndarray) -> str:
        if v.ndim == 0 and k in written:
            return in_user_unit(float(v), written[k], _kind(k))
        return _shown(v, mask) + property_unit(k)

    arrays = {k: np.asarray(v, dtype=float) for k, v in values.items()}
    for k, v in arrays.items():
        if k not in PROPERTY_RANGES:
            continue
        bad = ~in_range(k, v)
        if bad.any():
            expected = (
                "a finite value"
                if not np.isfinite(v[bad] if v.ndim else v).all()
                else (PROPERTY_RANGES[k][4])
            )
            raise error(f"{prefix}{k}: got {shown(k, v, bad)}, expected {expected}")
    if "Y0" in arrays and "L" in arrays:
        slope = math.pi * arrays["Y0"] / arrays["L"]
        bad = np.asarray(slope > MAX_INITIAL_SLOPE)
        if bad.any():
            s = slope[bad].flat[0] if slope.ndim else float(slope)
            raise error(
                f"{prefix}Y0: got {shown('Y0', arrays['Y0'], bad)} with L = "
                f"{shown('L', np.broadcast_to(arrays['L'], slope.shape), bad)} (initial slope "
                f"pi Y0/L = {s:.3g} rad); expected Y0 small against L (initial slope <= "
                f"{MAX_INITIAL_SLOPE} rad) for the moderate-rotation theory"
            )
    if "r" in arrays and "L" in arrays:
        bad = np.asarray(arrays["r"] >= arrays["L"])
        if bad.any():
            raise error(
                f"{prefix}r: got {shown('r', np.broadcast_to(arrays['r'], bad.shape), bad)}, "
                f"expected the radius of gyration << L (a slender column)"
            )


def property_from_text(name: str, value: Any, where: str = "", field: str | None = None) -> float:
    """A property value a user wrote in a file or on the command line, in SI: the one unit
    rule (``from_text``: dimensional values need their unit, ``E = 7428`` is refused) and
    the property's range, said in the user's unit (``'Y0: got -1 in, expected ...'``). The
    joint limits are checked once every value is known (``check_properties``). ``where``
    starts the message; ``field`` (default ``name``) is the key it names. Raises
    ``UnitError`` or ``PropertyError``."""
    head = f"{where}: " if where else ""
    field = field or name
    try:
        si = from_text(value, field, _kind(name))
    except UnitError as e:
        raise UnitError(f"{head}{e}") from None
    if name in PROPERTY_RANGES and not in_range(name, si):
        raise PropertyError(
            f"{head}{field}: got {in_user_unit(si, value, _kind(name))}, "
            f"expected {PROPERTY_RANGES[name][4]}"
        )
    return si


def validate(props: Properties, *, plausibility: bool = True) -> None:
    """Raise ``PropertyError`` naming the field when a concrete property is non-physical
    (``check_properties`` on every field), and warn (``UnitWarning``) when a single value is
    far outside what a spinal column has (``_inputs.plausible``: most likely a unit slip; the
    construction paths warn, the solve, with ``plausibility=False``, does not again). Skipped
    for traced values (inside jit/vmap), where checks cannot be made in Python."""
    leaves = [getattr(props, k) for k in PROPERTY_FIELDS]
    if any(isinstance(v, jax.core.Tracer) for v in leaves):
        return
    values = {k: getattr(props, k) for k in PROPERTY_FIELDS}
    check_properties(values)
    if plausibility:
        warn_implausible({k: float(v) for k, v in values.items() if np.ndim(v) == 0})
