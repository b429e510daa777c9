"""The one options object of a solve: every setting of ``simulate`` and ``simulate_batch``,
validated once, read by the Monte Carlo engine, the fits, the reports and the CLI.

Adding an option is one edit here: a field with its default and its metadata (unit kind,
range, help text). The TOML readers (``SolveOptions.from_table``) and the command line
(``spinejax._cli.option_flags``) are generated from these fields.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import diffrax as dfx
import equinox as eqx
import jax
import jax.core
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._basis import SUPPORTS
from .._components.kinematics import KINEMATICS, Kinematics, Moderate
from .._components.kinematics import kinematics as as_kinematics
from .._components.loading import component_from_text
from .._components.material import MATERIALS, Elastic, Material
from .._components.material import material as as_material
from .._components.parameters import COMPONENTS as PARAMETER_COMPONENTS
from .._components.restraint import RESTRAINTS, LinearRestraint, Restraint
from .._components.restraint import restraint as as_restraint
from .._components.seat import SEATS, Rigid, Seat
from .._components.seat import seat as as_seat
from .._errors import OptionError, UnitWarning
from .._inputs.plausible import user_stacklevel
from .._inputs.properties import Properties
from .._model.modal import ModelConfig
from .._units import from_text, user_value
from . import accuracy as _accuracy

# Solvers by name; a diffrax solver object is accepted as it is.
SOLVERS: dict[str, type[dfx.AbstractSolver]] = {
    "dopri8": dfx.Dopri8,
    "tsit5": dfx.Tsit5,
    "dopri5": dfx.Dopri5,
    "bosh3": dfx.Bosh3,
    "heun": dfx.Heun,
}


#: Largest mode count (``n_axial``, ``n_bending``): beyond it one solve takes minutes and
#: the quadrature of the nonlinear terms grows with the modes (n_axial + 2 n_bending + 16
#: points, ``default_quadrature``), so a larger count is refused rather than left to run
#: silently for minutes.
MAX_MODES = 256
#: Largest chain of the exact kinematics (``n_segments``): its explicit step shrinks like
#: 1 / N^2 (the chain's stiffest bending mode), so 1,024 segments already take minutes.
MAX_SEGMENTS = 1024
_MODES_WHY = "the limit of mode counts: beyond it one solve takes minutes"


def _component(default, converter, by_name, help: str, aliases: tuple[str, ...] = ()):
    """A field holding a component: the object (a pytree: its class shapes the program, its
    parameters are leaves) or one of ``by_name``'s names (``converter`` makes the object)."""
    meta = dict(kind="choice", help=help, choices=tuple(by_name), aliases=aliases)
    return eqx.field(default=default, converter=converter, metadata=meta)


def _opt(default: Any, help: str, *, kind: str, static: bool = True, **meta: Any):
    """A field with its metadata: ``kind`` is how a file or the command line writes it
    ('time' = a quantity with a time unit, 'int', 'tolerance', 'choice', 'bool', 'array',
    'object'); ``lo`` is an integer's minimum, ``choices`` a choice's values, ``cli`` False
    keeps it off the command line."""
    if kind == "time":  # a unit string or a pint Quantity is converted once, here
        return eqx.field(
            default=default,
            static=static,
            converter=_seconds,
            metadata=dict(kind=kind, help=help, **meta),
        )
    return eqx.field(default=default, static=static, metadata=dict(kind=kind, help=help, **meta))


def _seconds(v: Any) -> Any:
    """A time option's value [s], by the API's unit rule (``user_value``): ``'40 ms'`` or a
    pint Quantity converted; an array (or a traced value) is SI; a bare Python number is
    refused (``duration=40``: seconds or milliseconds?). A concrete value is stored as a
    NumPy float64 (an SI value by the same rule, so ``replace`` passes it again), and equal
    durations from any path share one compiled program."""
    v = user_value(v, "duration", "time")
    if isinstance(v, jax.core.Tracer) or np.ndim(v) > 0:
        return v
    return np.float64(v)


class SolveOptions(eqx.Module):
    """Every option of one solve (``simulate``, ``simulate_batch``; the CLI, Monte Carlo,
    sensitivity and fitting campaigns build one of these from their files and flags).

    Fields (units in brackets):
        duration: end time [s] (default 0.040, the paper's window), saved at ``n_save``
            equally spaced times from 0; ignored when ``ts`` is given.
        ts: save times [s], shape (T,), finite, non-negative, strictly increasing.
        n_axial, n_bending: mode counts (static: they shape arrays, a change recompiles),
            at most ``MAX_MODES`` (256): beyond it a solve takes minutes and the quadrature
            grows with the modes.
        supports: 'pinned' (the paper's) or 'clamped'.
        n_quad: Gauss-Legendre points of the nonlinear terms (0: enough to be exact for the
            modal wavenumbers, ``default_quadrature``).
        initial_shape: stress-free shape coefficients in the bending modes, shape
            (n_bending,), y0 = Y0 sum c_j psi_j; default the half-sine (pinned) or sin^2
            (clamped) with unit mid-span value.
        rtol, atol: step-size control of the adaptive Runge-Kutta.
        solver: 'dopri8' (default, 8th-order Dormand-Prince), 'tsit5', 'dopri5', 'bosh3',
            'heun', or a diffrax solver object. Dopri8 measured 1.2-1.8x faster than Tsit5
            here and 1.4-44x more accurate at equal rtol (benchmarks/solvers.py).
        max_steps: step limit; reaching it is reported as a failed solve, saying so.
        adjoint: diffrax adjoint; default ``RecursiveCheckpointAdjoint`` (reverse mode, for
            ``jax.grad``); ``diffrax.ForwardMode()`` or ``ForwardSensitivity()`` (the
            sensitivity equations beside the state: closer to the exact derivative; the
            fits use it) for ``jax.jacfwd``/``jvp``.
        fields: also return y(x, t) - y0 [m] and P(x, t) [N] on ``n_field`` stations.
        n_tail: axial modes beyond ``n_axial`` whose response to jumps of a(t) is added to
            the force outputs in closed form (0 turns it off); removes the 1/N ringing of
            the modal forces after a sudden onset. The closed form is the elastic rod's: it
            is not applied with a viscoelastic model.
        material: the column's law, a ``Material`` component or its name: ``Elastic()``
            ('elastic', default, the paper's), ``KelvinVoigt()`` ('kelvin_voigt',
            sigma = E (eps + kv_tau eps_t)), ``SLS()`` ('sls', standard linear solid,
            ``sls_tau``, ``sls_ratio``) or a law of one's own (a subclass of
            ``ElasticLaw``, docs/components.md). Its class shapes the program (a change
            recompiles); its parameters, and the properties it reads, are traced. Files and
            the command line also accept the older name ``viscoelastic``. See
            docs/refinements.md.
        seat: what carries the column's base, a ``Seat`` component or its name: ``Rigid()``
            ('rigid', default, the paper's: the base moves with the pulse) or ``Cushion()``
            ('cushion': the pulse is the seat pan's acceleration; a spring
            ``cushion_stiffness`` and damper ``cushion_damping`` in series carry the base
            mass ``base_mass`` and the column; needs both stiffness and mass > 0), or a
            cushion law of one's own (a subclass of ``Cushion``, docs/components.md). Its
            class shapes the program. The tail-mode force recovery (``n_tail``) is not
            applied with a cushion.
        restraint: the lateral restraint along the column, a ``Restraint`` component or its
            name: ``LinearRestraint()`` ('linear', default: a spring and dashpot per unit
            length, the properties ``restraint_stiffness`` and ``restraint_damping``, both 0
            in the paper) or one of one's own (a subclass of ``Restraint``,
            docs/components.md). Its class shapes the program.
        kinematics: a ``Kinematics`` component or its name: ``Moderate()`` ('moderate',
            default, the paper's moderate-rotation theory, the modal model) or ``Exact()``
            ('exact', the planar extensible elastica: finite rotations and exact stretch, on
            ``n_segments`` straight segments; the paper's elastic pinned column on a rigid
            seat with the half-sine bow, without modal damping or the other refinements;
            5-50x slower; ``docs/refinements.md``, *Exact kinematics*). Past 0.5 rad the
            moderate-rotation base force is off by up to 35 % (docs/model.md).
        n_segments: segments of the exact chain (even, 4 to ``MAX_SEGMENTS``; default 128:
            within 6e-3 of peak of 256 on the paper's 20 G case; the step count grows like
            its square).

        accuracy: the target error of the headline peaks (the column's maximum fibre
            stress, the base force, the mid-span deflection) as a fraction of the peak,
            from the finest level of the table (``spinejax._solve.accuracy.finest()``) up to
            1; None (the default): the discretisation as given. Set, it chooses ``n_axial``,
            ``n_bending``, ``rtol``, ``atol`` and ``n_tail`` from a table measured against a
            finer solve (``benchmarks/accuracy_table.py``; the coarsest level at or below
            the request), which must then be left at their defaults; ``measured_error``
            says what the table measured. ``SolveOptions(accuracy=1e-3)`` is what Monte
            Carlo and sensitivity runs use by default (``MC_ACCURACY``).

    Construction validates every field (``OptionError`` names the field, the value and
    what was expected); ``replace(**changes)`` returns a validated copy (a new
    ``accuracy`` chooses afresh; changing a field the accuracy chose is refused).
    """

    duration: float = _opt(np.float64(0.040), "simulated time", kind="time", static=False)
    n_save: int = _opt(401, "number of saved times", kind="int", lo=2)
    ts: Float[Array, " T"] | None = _opt(
        None, "save times [s]", kind="array", static=False, cli=False
    )
    n_axial: int = _opt(32, "number of axial modes", kind="int", lo=1, hi=MAX_MODES, why=_MODES_WHY)
    n_bending: int = _opt(
        32, "number of bending modes", kind="int", lo=1, hi=MAX_MODES, why=_MODES_WHY
    )
    supports: str = _opt("pinned", "end restraint of the column", kind="choice", choices=SUPPORTS)
    n_quad: int = _opt(0, "quadrature points (0 = exact for the modes)", kind="int", lo=0)
    initial_shape: Float[Array, " nb"] | None = _opt(
        None, "stress-free shape coefficients", kind="array", static=False, cli=False
    )
    rtol: float = _opt(
        1e-8, "relative tolerance of the time stepping", kind="tolerance", static=False
    )
    atol: float = _opt(
        1e-10, "absolute tolerance of the time stepping", kind="tolerance", static=False
    )
    solver: Any = _opt("dopri8", "Runge-Kutta solver", kind="choice", choices=tuple(SOLVERS))
    max_steps: int = _opt(100_000, "step limit of the solve", kind="int", lo=1)
    adjoint: Any = _opt(None, "diffrax adjoint", kind="object", cli=False)
    fields: bool = _opt(False, "also return the span-wise fields", kind="bool", cli=False)
    n_field: int = _opt(65, "stations of the span-wise fields", kind="int", lo=2, cli=False)
    n_tail: int = _opt(512, "closed-form tail modes of the forces (0 = off)", kind="int", lo=0)
    material: Material = _component(
        Elastic(), as_material, MATERIALS, "material model of the column", ("viscoelastic",)
    )
    seat: Seat = _component(Rigid(), as_seat, SEATS, "seat under the column: rigid or a cushion")
    restraint: Restraint = _component(
        LinearRestraint(), as_restraint, RESTRAINTS, "lateral restraint along the column"
    )
    kinematics: Kinematics = _component(
        Moderate(), as_kinematics, KINEMATICS, "moderate-rotation modal model or the exact elastica"
    )
    n_segments: int = _opt(
        128,
        "segments of the exact-kinematics chain (even)",
        kind="int",
        lo=4,
        hi=MAX_SEGMENTS,
        why="the limit of the chain: its step shrinks like 1 / n_segments^2",
    )
    accuracy: float | None = _opt(
        None,
        "target error of the headline peaks as a fraction of the peak: picks the mode "
        "counts, tolerances and tail modes from a measured table (unset: the mode counts "
        "and tolerance as given)",
        kind="accuracy",
    )

    def __post_init__(self):
        # accuracy= chooses the discretisation: the fields it chooses must be left at
        # their defaults (or equal the choice, as a copy made by replace holds them)
        if self.accuracy is None or not _accuracy_ok(self.accuracy):
            return  # a bad accuracy is refused by __check_init__, naming it
        row = _accuracy.choose(self.accuracy)
        for name in _accuracy.CHOSEN:
            given = getattr(self, name)
            if isinstance(given, jax.core.Tracer):
                continue
            if given != _FIELDS[name].default and given != row[name]:
                raise OptionError(
                    f"{name}: got {given!r} with accuracy={self.accuracy:g}, which chooses "
                    f"{name}={row[name]!r}; expected one or the other (accuracy picks "
                    f"{', '.join(_accuracy.CHOSEN)} from a measured table)"
                )
            setattr(self, name, row[name])

    def __check_init__(self):
        for f in dataclasses.fields(self):
            check_field(f, getattr(self, f.name))
        self.config  # noqa: B018  (validates the combination)
        # the combinations the components cannot run with, refused where they meet
        self.kinematics.check_options(self)

    # ---- derived -----------------------------------------------------------------------
    @property
    def config(self) -> ModelConfig:
        """The model part (mode counts, supports, quadrature, material model)."""
        return ModelConfig(
            self.n_axial,
            self.n_bending,
            self.supports,
            self.n_quad,
        )

    @property
    def components(self) -> dict[str, Any]:
        """The model's components that ``assemble`` composes, by its keywords (material,
        seat, restraint; the kinematics chooses the model itself)."""
        return {name: getattr(self, name) for name in OWN_COMPONENTS}

    @property
    def measured_error(self) -> float | None:
        """The discretisation's measured error (the largest over the accuracy table's
        training cases of the headline peaks' | max_t |c| - max_t |c_ref| | / max_t |c_ref|,
        measured on the elastic column on a rigid seat): the table row's with ``accuracy``,
        the converged defaults' at the default discretisation, None for another
        discretisation (not measured)."""
        if self.accuracy is not None:
            return float(_accuracy.choose(self.accuracy)["measured_error"])
        if all(getattr(self, k) == _FIELDS[k].default for k in _accuracy.CHOSEN) and (
            self.solver == "dopri8" and self.supports == "pinned"
        ):
            return _accuracy.converged_error()
        return None

    @property
    def diffrax_solver(self) -> dfx.AbstractSolver:
        return SOLVERS[self.solver]() if isinstance(self.solver, str) else self.solver

    @property
    def diffrax_adjoint(self) -> dfx.AbstractAdjoint:
        return dfx.RecursiveCheckpointAdjoint() if self.adjoint is None else self.adjoint

    def save_times(self) -> Float[Array, " T"]:
        """The save times [s], shape (T,): ``ts`` or ``n_save`` points over ``duration``."""
        if self.ts is not None:
            return jnp.asarray(self.ts)
        return jnp.linspace(0.0, self.duration, self.n_save)

    @property
    def t_end(self) -> float:
        """The last save time [s] (concrete options only)."""
        # a NumPy float: an SI value by the API's unit rule, so it passes back in
        return np.float64(np.asarray(self.ts)[-1] if self.ts is not None else self.duration)

    # ---- building ----------------------------------------------------------------------
    def replace(self, **changes: Any) -> SolveOptions:
        """A validated copy with some fields changed; unknown names raise ``TypeError``
        (``viscoelastic`` is the older name of ``material``)."""
        changes = _unalias(changes)
        unknown = set(changes) - set(OPTION_NAMES)
        if unknown:
            raise TypeError(
                f"unknown solve option {sorted(unknown)[0]!r}; the options are "
                f"{', '.join(OPTION_NAMES)} (see SolveOptions)"
            )
        if "accuracy" in changes:  # a new accuracy chooses afresh what it chooses
            for name in _accuracy.CHOSEN:
                changes.setdefault(name, _FIELDS[name].default)
        elif self.accuracy is not None:
            for name in _accuracy.CHOSEN:
                if name in changes and changes[name] != getattr(self, name):
                    raise OptionError(
                        f"{name}: got {changes[name]!r} with accuracy={self.accuracy:g}, "
                        f"which chooses {name}={getattr(self, name)!r}; expected one or the "
                        "other (replace(accuracy=None, ...) sets the discretisation by hand)"
                    )
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_table(
        cls,
        table: Mapping[str, Any],
        *,
        where: str = "model",
        base: SolveOptions | None = None,
        aliases: Mapping[str, str] | None = None,
        error: type[Exception] = OptionError,
        here: Path | None = None,
    ) -> SolveOptions:
        """Options from a file's table (a TOML ``[model]`` section): times are quantities
        with a unit ("40 ms"); a component (``material``, ``seat``) by its name or, one of
        one's own, as ``"FILE.py:Class"`` or ``{ class = "FILE.py:Class", NAME = value }``
        (the file relative to ``here``, the file's folder; default the working directory);
        other fields as in ``SolveOptions``. Unknown keys and bad values raise ``error``
        naming ``where.key``."""
        aliases = {**_ALIASES, **dict(aliases or {})}
        kw: dict[str, Any] = {}
        for key, value in table.items():
            name = aliases.get(key, key)
            f = _FIELDS.get(name)
            if f is None or not f.metadata.get("file", f.metadata.get("cli", True)):
                known = sorted(
                    set(n for n, g in _FIELDS.items() if g.metadata.get("cli", True)) | set(aliases)
                )
                raise error(f"{where}.{key}: unknown option; expected one of {', '.join(known)}")
            try:
                if name in OWN_COMPONENTS:
                    value = component_from_text(value, here or Path.cwd(), f"{where}.{key}")
                kw[name] = _from_text(f, value, f"{where}.{key}")
            except OptionError as e:
                raise error(str(e)) from None
        try:
            return (base or cls()).replace(**kw)
        except OptionError as e:
            raise error(f"{where}.{e}") from None


#: The options that hold a component, and the component's interface.
_COMPONENTS: dict[str, type] = {
    "material": Material,
    "seat": Seat,
    "restraint": Restraint,
    "kinematics": Kinematics,
}
#: The options that hold a component, by name (summary files record them by their labels).
COMPONENT_OPTIONS = tuple(_COMPONENTS)
#: The components a user may write one of their own of (a file or the command line names
#: it 'FILE.py:Class', a fit frees its parameters by path), which ``assemble`` composes;
#: the kinematics is one of the solve's two (``KINEMATICS``).
OWN_COMPONENTS = PARAMETER_COMPONENTS
OPTION_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(SolveOptions))
_FIELDS = {f.name: f for f in dataclasses.fields(SolveOptions)}
#: Older names of options, still read (files written before the material component).
_ALIASES = {a: f.name for f in _FIELDS.values() for a in f.metadata.get("aliases", ())}


def _unalias(changes: dict[str, Any]) -> dict[str, Any]:
    for old, new in _ALIASES.items():
        if old in changes:
            if new in changes:
                raise OptionError(f"{old}: given with {new}, its newer name; expected one of them")
            changes = {(new if k == old else k): v for k, v in changes.items()}
    return changes


def option_field(name: str) -> dataclasses.Field:
    """The dataclass field of option ``name``, with its metadata (kind, help, range)."""
    return _FIELDS[name]


def _from_text(f: dataclasses.Field, value: Any, where: str) -> Any:
    """A file's or the command line's value of field ``f`` as the field takes it."""
    kind = f.metadata["kind"]
    if kind == "time":  # the one unit rule (a bare number is refused), in SI
        try:
            return np.float64(from_text(value, where, "time"))
        except ValueError as e:
            raise OptionError(str(e)) from None
    if kind in ("tolerance", "accuracy") and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _accuracy_ok(v: Any) -> bool:
    return (
        isinstance(v, float | int)
        and not isinstance(v, bool)
        and _accuracy.finest() * (1 - 1e-12) <= v < 1
    )


#: Runs longer than this [s] warn: a bare number is seconds, and such a duration is most
#: likely milliseconds meant (the paper's window is 0.040 s; a long drop record is ~2 s).
MAX_PLAUSIBLE_DURATION = 10.0


def check_field(f: dataclasses.Field, v: Any) -> None:
    name, kind = f.name, f.metadata["kind"]
    if isinstance(v, jax.core.Tracer):
        return
    if kind == "int":
        lo = f.metadata["lo"]
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
            raise OptionError(f"{name}: got {v!r}, expected an integer >= {lo}")
        hi = f.metadata.get("hi")
        if hi is not None and v > hi:
            raise OptionError(f"{name}: got {v!r}, expected at most {hi} ({f.metadata['why']})")
    elif kind == "tolerance":
        if isinstance(v, bool) or not isinstance(v, float | int) or not 0 < v < 1:
            raise OptionError(f"{name}: got {v!r}, expected a tolerance in (0, 1)")
    elif kind == "accuracy":
        if v is not None and not _accuracy_ok(v):
            raise OptionError(
                f"{name}: got {v!r}, expected a fraction of peak in [{_accuracy.finest():g}, 1) "
                "(the levels the table measured; unset, the discretisation is as given, and "
                f"the converged defaults measure {_accuracy.converged_error():.1e})"
            )
    elif kind == "time":
        if (
            isinstance(v, bool)
            or not isinstance(v, float | int)
            or not (math.isfinite(v) and v > 0)
        ):
            shown = float(v) if isinstance(v, float | int) else v  # not np.float64(...)
            raise OptionError(f"{name}: got {shown!r} s, expected a positive finite time")
        if v > MAX_PLAUSIBLE_DURATION:
            warnings.warn(
                f"{name} = {v:g} s is longer than any ejection or drop test (the model's "
                f"runs last milliseconds to seconds); a bare number is seconds: if it was "
                f"meant as {v:g} ms, write '{v:g} ms'",
                UnitWarning,
                stacklevel=user_stacklevel(),
            )
    elif kind == "bool":
        if not isinstance(v, bool):
            raise OptionError(f"{name}: got {v!r}, expected True or False")
    elif kind == "choice":
        if name == "solver" and isinstance(v, dfx.AbstractSolver):
            return
        if name == "kinematics" and isinstance(v, Kinematics):
            if type(v) not in KINEMATICS.values():
                raise OptionError(
                    f"kinematics: got {type(v).__name__}(), expected one of "
                    f"{[f'{k.__name__}()' for k in KINEMATICS.values()]} (the solve has these "
                    "two; a kinematics of one's own is not supported)"
                )
            return
        if name in _COMPONENTS and isinstance(v, _COMPONENTS[name]):
            return
        if name in _COMPONENTS and isinstance(v, type) and issubclass(v, _COMPONENTS[name]):
            raise OptionError(
                f"{name}: got the class {v.__name__}, expected an instance of it "
                f"({v.__name__}(...), its parameters as arguments)"
            )
        if v not in f.metadata["choices"]:
            extra = {
                "solver": " or a diffrax solver",
                "material": " or a spinejax.Material",
                "seat": " or a spinejax.Seat",
                "restraint": " or a spinejax.Restraint",
                "kinematics": " or a spinejax.Kinematics",
            }
            extra = extra.get(name, "")
            raise OptionError(
                f"{name}: got {v!r}, expected one of {list(f.metadata['choices'])}{extra}"
            )
    elif name == "adjoint":
        if v is not None and not isinstance(v, dfx.AbstractAdjoint):
            raise OptionError(f"adjoint: got {v!r}, expected a diffrax adjoint or None")
    elif name == "ts" and v is not None:
        ts = np.asarray(v)
        if ts.ndim != 1 or ts.shape[0] < 1:
            raise OptionError(f"ts: expected a 1-D array of save times [s], got shape {ts.shape}")
        if not np.all(np.isfinite(ts)) or np.any(ts < 0) or np.any(np.diff(ts) <= 0):
            raise OptionError(
                "ts: expected finite, non-negative, strictly increasing save times [s]"
            )
    elif name == "initial_shape" and v is not None:
        if np.ndim(v) != 1:
            raise OptionError(
                f"initial_shape: got shape {np.shape(v)}, expected (n_bending,) coefficients"
            )


def option_help(name: str) -> str:
    """The help text of option ``name`` (for the CLI and docs)."""
    return _FIELDS[name].metadata["help"]


def check_for_model(props: Properties, opts: SolveOptions) -> None:
    """The checks that depend on the model's components (``validate`` holds the rest): the
    material's own (``Material.check``: the SLS needs a positive relaxation time
    ``sls_tau``), the seat's (``Seat.check``: a cushion needs a positive stiffness and base
    mass); kinematics='exact' needs the refinements of the modal model off
    (``EXACT_ZERO``). Skipped for traced values."""
    opts.kinematics.check(props)
    opts.material.check(props)
    opts.seat.check(props)
