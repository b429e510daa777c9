"""Base-acceleration pulses a(t) (+Gz, headward), dimensional: seconds in, m/s^2 out.

Every pulse is an ``eqx.Module`` whose ``amplitude`` [m/s^2] is a differentiable leaf.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import warnings
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._errors import PulseError, PulseWarning, UnitError
from .._units import G0, time_column_scale, user_value
from .plausible import user_stacklevel

_asarray = jnp.asarray
#: Peak [G] of an analytic ``--pulse`` when no ``gz`` is given.
DEFAULT_GZ = 20.0


class Pulse(eqx.Module):
    """Interface: ``pulse(t)`` gives a(t) [m/s^2] for t [s]; ``jump_times()`` lists the
    instants [s] where a(t) or its slope jumps (scalars, or arrays of instants), so the step
    controller can step onto them."""

    amplitude: eqx.AbstractVar[Float[Array, ""]]

    def __call__(self, t):
        raise NotImplementedError

    def jump_times(self) -> list:
        return []

    def describe(self) -> str:
        """A short text naming the pulse (as ``--pulse`` spells it, where it has a spelling)."""
        return type(self).__name__

    def __repr__(self) -> str:
        # the values, not equinox's array shapes ('HalfSine(half-sine:30, 20 G)'); a traced
        # pulse keeps equinox's repr
        try:
            return f"{type(self).__name__}({self.describe()}, {float(self.peak_G):.6g} G)"
        except Exception:  # noqa: BLE001 - a tracer or an unfinished object
            return eqx.Module.__repr__(self)

    def steps(self) -> list:
        """Discontinuities of a(t) itself, as (time [s], jump [m/s^2]) pairs. A jump excites
        every axial mode at once; the solver adds the response of the modes beyond the
        truncation to the force outputs in closed form (see ``_solve.outputs._tail_forces``)."""
        return []

    def jumps_after_start(self) -> bool:
        """Whether a(t) itself jumps at some t > 0 (static). Such an instant is fixed in
        seconds, so in the solver's time t / (r/c) it moves with the properties, and the
        forward-sensitivity equations would miss the impulse its motion puts into the
        tangent (``ForwardSensitivity`` then acts as ``diffrax.ForwardMode``). By default any
        listed step counts; a pulse whose only jump is at t = 0 says False."""
        return bool(self.steps())

    def jump_array(self, dtype: Any = None) -> Float[Array, " J"] | None:
        """Every instant of ``jump_times()`` [s] as one sorted array (what a step
        controller's ``jump_ts`` takes), None when there is none."""
        jumps = self.jump_times()
        if not jumps:
            return None
        return jnp.sort(jnp.concatenate([jnp.ravel(jnp.asarray(j, dtype)) for j in jumps]))

    def end(self) -> Float[Array, ""] | None:
        """End time [s] of a finite pulse (a JAX scalar: traceable), None for a sustained
        one. By default the last of ``jump_times()`` when it lists any, else None."""
        jumps = self.jump_array()
        return None if jumps is None else jumps[-1]

    def rescaled(self, amplitude, scale) -> Pulse:
        """The same shape with peak ``amplitude`` [m/s^2] and its times multiplied by
        ``scale`` (traceable: both may be JAX values); what an uncertainty spec samples.
        A pulse without a time scale of its own refuses (``PulseError``)."""
        raise PulseError(f"unsupported pulse {type(self).__name__} for an uncertainty spec")

    def check_against(self, duration: float) -> None:
        """Warn (``PulseWarning``) when the pulse looks wrong for a run of ``duration`` [s];
        nothing to say by default (``Tabulated`` checks its span)."""

    def title(self) -> str:
        """``describe()`` as a title or header shows it (a file by its name alone)."""
        return self.describe()

    def record_fields(self) -> dict:
        """What summary.json's pulse record adds for this kind of pulse (``_report.peaks.
        pulse_record``); none by default."""
        return {}

    @property
    def peak_G(self) -> Float[Array, ""]:
        return self.amplitude / G0


class Constant(Pulse):
    """The paper's forcing: a(t) = amplitude for t >= 0 (suddenly applied, then held)."""

    amplitude: Float[Array, ""] = eqx.field(converter=_asarray)

    def __call__(self, t):
        return self.amplitude * jnp.ones_like(t)

    def steps(self):
        return [(jnp.zeros_like(self.amplitude), self.amplitude)]

    def jumps_after_start(self) -> bool:
        return False  # its one jump is at t = 0, which no time unit moves

    def end(self) -> None:
        return None  # sustained

    def rescaled(self, amplitude, scale) -> Constant:
        return Constant(amplitude=amplitude)

    def describe(self) -> str:
        return "constant"


class HalfSine(Pulse):
    """a(t) = amplitude sin(pi t / duration) for 0 <= t <= duration, else 0."""

    amplitude: Float[Array, ""] = eqx.field(converter=_asarray)
    duration: Float[Array, ""] = eqx.field(converter=_asarray)

    def __call__(self, t):
        inside = (t >= 0) & (t <= self.duration)
        return jnp.where(inside, self.amplitude * jnp.sin(jnp.pi * t / self.duration), 0.0)

    def jump_times(self):
        return [self.duration]

    def end(self) -> Float[Array, ""]:
        return self.duration

    def rescaled(self, amplitude, scale) -> HalfSine:
        return HalfSine(amplitude=amplitude, duration=self.duration * scale)

    def describe(self) -> str:
        return f"half-sine:{float(self.duration) * 1e3:g}"


class Trapezoid(Pulse):
    """Linear rise over ``rise`` [s], plateau ``plateau`` [s], linear fall over ``fall`` [s]."""

    amplitude: Float[Array, ""] = eqx.field(converter=_asarray)
    rise: Float[Array, ""] = eqx.field(converter=_asarray)
    plateau: Float[Array, ""] = eqx.field(converter=_asarray)
    fall: Float[Array, ""] = eqx.field(converter=_asarray)

    def __call__(self, t):
        t1 = self.rise
        t2 = t1 + self.plateau
        t3 = t2 + self.fall
        up = jnp.clip(t / jnp.maximum(self.rise, 1e-300), 0.0, 1.0)
        down = jnp.clip((t3 - t) / jnp.maximum(self.fall, 1e-300), 0.0, 1.0)
        shape = jnp.where(t < t1, up, jnp.where(t <= t2, 1.0, down))
        return self.amplitude * jnp.where(t >= 0, shape, 0.0)

    def jump_times(self):
        t1 = self.rise
        t2 = t1 + self.plateau
        return [t1, t2, t2 + self.fall]

    def end(self) -> Float[Array, ""]:
        return self.rise + self.plateau + self.fall

    def rescaled(self, amplitude, scale) -> Trapezoid:
        return Trapezoid(
            amplitude=amplitude,
            rise=self.rise * scale,
            plateau=self.plateau * scale,
            fall=self.fall * scale,
        )

    def describe(self) -> str:
        ms = [float(v) * 1e3 for v in (self.rise, self.plateau, self.fall)]
        return "trapezoid:" + ",".join(f"{v:g}" for v in ms)


class Tabulated(Pulse):
    """A measured pulse: ``amplitude * shape(t)``, linear interpolation between samples.

    ``times`` [s] strictly increasing; ``shape`` dimensionless (normalised to a peak |shape|
    of 1 by ``from_arrays``/``from_csv``, so ``amplitude`` is the peak). a(t) is zero
    before the first and after the last tabulated time: a table that ends before the run
    does leaves the column in free vibration from then on (``check_against`` warns when the
    table spans under 1 % of the run). ``measured_peak_G`` is the table's own peak;
    ``scaled_to_G`` is the peak it was scaled to (``scaled``), None when used as measured.

    Every sample is a step end of the solve (``jump_times``: the slope jumps there), which
    keeps a forward-sensitivity Jacobian through the table as accurate as through an
    analytic pulse (2.8e-8 of a column's peak from central differences on a 61-sample
    half-sine, against 2.3e-4 stepping across the samples) and costs no time at 1-10 kHz
    (measured: 311 steps against 347 at 1 kHz, the same time at 10 kHz); a table sampled far
    finer than the response needs costs a step per sample: resample it.
    """

    amplitude: Float[Array, ""] = eqx.field(converter=_asarray)
    times: Float[Array, " n"] = eqx.field(converter=_asarray)
    shape: Float[Array, " n"] = eqx.field(converter=_asarray)
    source: str = eqx.field(static=True, default="table")
    measured_peak_G: float | None = eqx.field(static=True, default=None)
    scaled_to_G: float | None = eqx.field(static=True, default=None)
    unit_warned: bool = eqx.field(static=True, default=False)

    def __call__(self, t):
        inside = (t >= self.times[0]) & (t <= self.times[-1])
        return jnp.where(inside, self.amplitude * jnp.interp(t, self.times, self.shape), 0.0)

    def describe(self) -> str:
        """``'seat.csv (16 G as measured)'`` or ``'seat.csv (scaled from 16 G to 20 G)'``."""
        if self.measured_peak_G is None:
            return self.source
        if self.scaled_to_G is None:
            return f"{self.source} ({self.measured_peak_G:.4g} G as measured)"
        return f"{self.source} (scaled from {self.measured_peak_G:.4g} G to {self.scaled_to_G:g} G)"

    def title(self) -> str:
        """``describe()`` with the file named by its name alone, not its path."""
        return self.describe().replace(self.source, Path(self.source).name, 1)

    def record_fields(self) -> dict:
        """The file, its measured and scaled peaks and its time span (a(t) is zero after
        its end)."""
        t_ms = np.asarray(self.times) * 1e3
        return dict(
            file=self.source,
            measured_peak_G=self.measured_peak_G,
            scaled_to_G=self.scaled_to_G,
            table_ms=[float(t_ms[0]), float(t_ms[-1])],
            after_table="a(t) = 0 after the table's last time",
        )

    def steps(self):
        return [
            (self.times[0], self.amplitude * self.shape[0]),
            (self.times[-1], -self.amplitude * self.shape[-1]),
        ]

    def jump_times(self):
        # every sample: a(t) is linear between samples, so its slope jumps at each, and a
        # step across one is a step across a kink of the right-hand side (the state's error
        # control shrinks such steps; a forward tangent's, which has none, is not: 2e-4 of a
        # Jacobian column's peak measured on a 61-sample half-sine); one array, not a list
        # of scalars, so a table of thousands of samples costs one op
        return [self.times]

    def jumps_after_start(self) -> bool:
        """True unless the table is known to be continuous after t = 0: its first value is
        at t = 0 or zero, and its last value is zero (a table read from a file or arrays:
        concrete). "Zero" is below 1e-12 of the table's peak, so the round-off of a sampled
        sine's last zero (1e-16) is no jump. A traced table counts as jumping (the safe
        answer: ``ForwardMode``)."""
        try:
            t0, first, last = (float(v) for v in (self.times[0], self.shape[0], self.shape[-1]))
            peak = float(np.max(np.abs(np.asarray(self.shape))))
        except (TypeError, jax.errors.ConcretizationTypeError):
            return True
        tiny = 1e-12 * peak
        return (t0 > 0 and abs(first) > tiny) or abs(last) > tiny

    def end(self) -> Float[Array, ""]:
        return self.times[-1]  # the table holds zero after it

    def rescaled(self, amplitude, scale) -> Tabulated:
        """The same table at peak ``amplitude`` with its times times ``scale`` (its
        measured and scaled peaks are not carried: it runs at the sample's own)."""
        return Tabulated(
            amplitude=amplitude, times=self.times * scale, shape=self.shape, source=self.source
        )

    def scaled(self, gz: float) -> Tabulated:
        """The same table scaled so that its peak |a| is ``gz`` G (recorded in
        ``scaled_to_G``; ``describe`` says so)."""
        gz = _positive(gz, "gz")
        return Tabulated(
            amplitude=gz * G0,
            times=self.times,
            shape=self.shape,
            source=self.source,
            measured_peak_G=self.measured_peak_G,
            scaled_to_G=gz,
            unit_warned=self.unit_warned,
        )

    def check_against(self, duration: float) -> None:
        """Warn (``PulseWarning``) when the table spans less than 1 % of a run of
        ``duration`` [s], or the run ends before the table's second time: most likely a
        time column in the wrong unit (not again when ``from_csv`` already warned of its
        time column's unit). ``simulate`` calls it."""
        if self.unit_warned:
            return
        t = np.asarray(self.times)  # numpy: the check may run inside a trace (jit, jacfwd)
        span = float(t[-1] - t[0])
        if span < 0.01 * float(duration):
            warnings.warn(
                f"{self.source}: the pulse spans {span * 1e3:.4g} ms, under 1 % of the "
                f"{float(duration) * 1e3:.4g} ms run (a(t) is zero after the table ends); "
                "check the time column's unit (t_ms or t_s)",
                PulseWarning,
                stacklevel=user_stacklevel(),
            )
        elif float(t[1]) >= float(duration):
            warnings.warn(
                f"{self.source}: the {float(duration) * 1e3:.4g} ms run ends before the "
                f"table's second time ({float(t[1]) * 1e3:.4g} ms), so it sees one "
                "interval of the table; check the time unit (from_arrays takes seconds)",
                PulseWarning,
                stacklevel=user_stacklevel(),
            )

    @classmethod
    def from_arrays(cls, times, accel, *, source: str = "table") -> Tabulated:
        """A table of times and base accelerations, used at its own amplitude.

        Args:
            times: shape (n,), increasing: an array (or list) in seconds, SI by the API's
                unit rule, or a pint Quantity array in any time unit.
            accel: shape (n,): an array (or list) in m/s^2, or a pint Quantity array (in G:
                ``a_G * sj.G0``, since pint's ``G`` is the gravitational constant).
            source: a name for messages and plots.
        """
        t = np.asarray(user_value(_array(times), "times", "time"), dtype=float)
        a = np.asarray(user_value(_array(accel), "accel", "acceleration"), dtype=float)
        _check_table(t, a, source)
        peak = float(np.max(np.abs(a)))
        if peak == 0:
            raise PulseError(f"{source}: acceleration column is identically zero")
        return cls(
            amplitude=peak, times=t, shape=a / peak, source=source, measured_peak_G=peak / G0
        )

    @classmethod
    def from_csv(cls, path: str | Path, *, unit: str | None = None) -> Tabulated:
        """Read a pulse CSV, used at its own amplitude: a time column ``t_ms`` or ``t_s``
        (the unit is read from the name: ``time_column_scale``) and one acceleration column
        named ``a_G`` or ``a_m_s2`` (or just ``a`` with ``unit`` = 'G' | 'm/s2').

        Warns (``PulseWarning``) when the times look like the other unit: ``t_s`` running to
        40 or more (an ejection pulse lasts well under 1 s) or ``t_ms`` ending before 0.5."""
        path = Path(path)
        where = f"pulse file {str(path)!r}"
        if not path.exists():
            raise FileNotFoundError(f"{where} does not exist")
        with path.open(newline="") as fh:
            rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
        if len(rows) < 3:
            raise PulseError(f"{where}: expected a header and at least 2 rows")
        header = [h.strip() for h in rows[0]]
        acol = next((h for h in header if h in ("a_G", "a_m_s2", "a")), None)
        if acol is None:
            raise PulseError(
                f"{where}: no acceleration column; expected a column named 'a_G' (in G) or "
                f"'a_m_s2' (in m/s^2), got {header}"
            )
        others = [h for h in header if h != acol]
        tcol = next((h for h in header if h in ("t_ms", "t_s")), others[0] if others else None)
        if tcol is None:
            raise PulseError(f"{where}: no time column; expected 't_ms' or 't_s', got {header}")
        try:
            t_scale = time_column_scale(tcol, where)
        except UnitError as e:
            raise PulseError(str(e)) from None
        acol_unit = _accel_unit(acol, unit, where)
        ti, ai = header.index(tcol), header.index(acol)
        t, a = [], []
        for n, row in enumerate(rows[1:], start=2):
            try:
                t.append(float(row[ti]))
                a.append(float(row[ai]))
            except (ValueError, IndexError):
                raise PulseError(
                    f"{where}, line {n}: non-numeric or missing value in {row}"
                ) from None
        warned = _warn_unit_lookalike(tcol, t[-1], where)
        t = np.asarray(t) * t_scale
        a = np.asarray(a) * (G0 if acol_unit == "G" else 1.0)
        tab = cls.from_arrays(t, a, source=str(path))
        return dataclasses.replace(tab, unit_warned=warned) if warned else tab


def _accel_unit(acol: str, unit: str | None, where: str) -> str:
    if acol == "a":
        if unit is None:
            raise PulseError(
                f"{where}: column 'a' has no unit; name it 'a_G' or 'a_m_s2', "
                "or pass unit='G'|'m/s2'"
            )
        acol_unit = unit
    else:
        acol_unit = "G" if acol == "a_G" else "m/s2"
    if acol_unit not in ("G", "m/s2"):
        raise PulseError(f"{where}: unknown unit {acol_unit!r}; expected 'G' or 'm/s2'")
    return acol_unit


def _warn_unit_lookalike(tcol: str, last: float, where: str) -> bool:
    """Warn when the time column's values look like the other unit; returns whether it did."""
    if tcol == "t_s" and last >= 40:
        warnings.warn(
            f"{where}: column 't_s' runs to {last:g} s, long for an acceleration pulse "
            "(well under 1 s); if these are milliseconds, name the column 't_ms'",
            PulseWarning,
            stacklevel=3,
        )
        return True
    if tcol == "t_ms" and last < 0.5:
        warnings.warn(
            f"{where}: column 't_ms' ends at {last:g} ms, short for an acceleration pulse; "
            "if these are seconds, name the column 't_s'",
            PulseWarning,
            stacklevel=3,
        )
        return True
    return False


def _positive(v, name):
    v = float(v)
    if not (math.isfinite(v) and v > 0):
        raise PulseError(f"{name}: got {v}, expected a positive finite number")
    return v


def _nonneg(v, name):
    v = float(v)
    if not (math.isfinite(v) and v >= 0):
        raise PulseError(f"{name}: got {v}, expected a non-negative finite number")
    return v


def _array(v: Any) -> Any:
    """A list or tuple of numbers as the array it stands for (SI by contract)."""
    return np.asarray(v, dtype=float) if isinstance(v, list | tuple) else v


def _check_table(t, a, source):
    if t.ndim != 1 or a.shape != t.shape:
        raise PulseError(f"{source}: time and acceleration must be 1-D of equal length")
    if t.size < 2:
        raise PulseError(f"{source}: need at least 2 samples, got {t.size}")
    if not np.all(np.isfinite(t)):
        raise PulseError(
            f"{source}: time column has non-finite values at rows "
            f"{np.where(~np.isfinite(t))[0].tolist()}"
        )
    if not np.all(np.isfinite(a)):
        raise PulseError(
            f"{source}: acceleration column has non-finite values at rows "
            f"{np.where(~np.isfinite(a))[0].tolist()}"
        )
    bad = np.where(np.diff(t) <= 0)[0]
    if bad.size:
        raise PulseError(
            f"{source}: time column must be strictly increasing; not at row {int(bad[0]) + 1} "
            f"(t = {t[bad[0]]} s then {t[bad[0] + 1]} s)"
        )


def pulse_end(pulse: Pulse):
    """End time [s] of a finite pulse, or None for a sustained one.

    ``HalfSine``: its duration; ``Trapezoid``: rise + plateau + fall; ``Tabulated``: the
    last tabulated time (the table holds zero after it); ``Constant``: None. Another pulse
    ends at its last jump time when it declares any (``jump_times()``), else None. A JAX
    scalar for the finite pulses (traceable, so a pulse's durations may be traced).
    Each pulse says it (``Pulse.end``).
    """
    return pulse.end()


def pulse_end_time(pulse: Pulse) -> float | None:
    """End time [s] of a finite pulse as a float (``pulse_end``), or None for a sustained
    one (concrete pulses only)."""
    end = pulse_end(pulse)
    return None if end is None else float(end)


def covering_duration(pulse: Pulse, duration: float) -> float:
    """The run's duration [s] when none is given: ``duration`` (the default window, the
    paper's 40 ms) or the pulse's end when that is later, so that a run covers its pulse
    (a measured 99 ms seat pulse runs 99 ms, not 40). A sustained pulse keeps ``duration``."""
    end = pulse_end_time(pulse)
    return float(duration) if end is None else max(float(duration), end)


__all__ = [
    "Pulse",
    "Constant",
    "HalfSine",
    "Trapezoid",
    "Tabulated",
    "pulse_end",
    "pulse_end_time",
    "covering_duration",
]
