"""Local sensitivities: normalized derivatives d ln(output) / d ln(input) at the nominal
point (every uncertain input at its median, the rest fixed), by forward-mode AD
(``jax.jacfwd`` through the solve with ``diffrax.ForwardMode``), for the scalar outputs and
as time histories of the channels, p dy(t)/dp / max_t |y|."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import diffrax as dfx
import jax
import jax.numpy as jnp
import numpy as np

from .._dri import dri
from .._errors import SolveError
from .._inputs.properties import Properties
from .._misc import to_document
from .._solve.solve import simulate
from .._units import G0
from .._uq import CENSORING_NOTE, FIELDS, Spec, peak_outputs, pulse_end_time, scaled_pulse

# Time-history channels of the local analysis.
LOCAL_CHANNELS = (
    "midspan_stress_total",
    "midspan_stress_bending",
    "midspan_stress_axial",
    "base_force",
    "head_force",
    "midspan_deflection",
)
_NOTE = (
    "elasticity = d ln(output) / d ln(input) at the nominal point (uncertain inputs at "
    "their medians), by forward-mode AD through the solve (peaks: the derivative of "
    "the sampled maximum). Time histories: p dy(t)/dp / max_t |y(t)|. DRI: central "
    "differences (it depends on the pulse only)."
)
_NOTE_D = " d follows r (d = sqrt(3) r) as in the Monte Carlo."


_CSV = {"json": False}  # the time histories: local_timeseries.csv, not sensitivity.json


@dataclass(frozen=True)
class LocalSensitivity:
    """The local analysis of a spec (``local_sensitivity``).

    ``inputs``: the inputs differentiated (the spec's uncertain properties, mu, G level and
    pulse duration with a non-zero nominal value; what it fixes is not differentiated);
    ``nominal_si``: their values (SI; G for gz); ``uncertain``: the spec's uncertain inputs
    (the strength too); ``outputs_si``: nominal output values (SI);
    ``elasticity[output][input]`` = d ln(output)/d ln(input) (None where the output is 0);
    ``ranking[output]``: inputs by |elasticity|; ``t`` (T,) [s]; ``series[channel]`` (T,)
    [SI] and ``series_sensitivity[channel]`` (T, inputs) = p dy/dp / max |y|; ``run``:
    seconds, spec and model when it came from ``run_sensitivity``. ``to_json()`` is
    sensitivity.json (the time histories go to local_timeseries.csv)."""

    inputs: list[str]
    nominal_si: dict[str, float]
    uncertain: list[str]
    outputs_si: dict[str, float]
    elasticity: dict[str, dict[str, float | None]]
    ranking: dict[str, list[str]]
    t: np.ndarray = field(metadata=_CSV)
    channels: list[str]
    series: dict[str, np.ndarray] = field(metadata=_CSV)
    series_sensitivity: dict[str, np.ndarray] = field(metadata=_CSV)
    note: str
    caveats: tuple[str, ...] = ()
    run: dict[str, Any] = field(default_factory=dict, metadata={"json_flatten": True})

    method = "local"

    def to_json(self) -> dict[str, Any]:
        # a run's time histories are in local_timeseries.csv beside sensitivity.json
        written = {"timeseries_file": "local_timeseries.csv"} if self.run else {}
        return to_document(self, first={"method": self.method}, last=written)


def _local_inputs(spec: Spec) -> tuple[list[str], dict[str, float]]:
    """The inputs of the local analysis and the nominal point (SI; G for gz): the inputs
    are the spec's uncertain model inputs (properties, mu, gz, the pulse duration; not the
    strength, which no model output depends on) with a non-zero nominal value; the point
    holds every property (d where it follows r too), gz, the duration where the pulse
    ends, and mu where the spec uses it."""
    x = spec.transform(np.full((1, spec.dim), 0.5)) if spec.dim else np.zeros((1, 0))
    props, forcing, _ = spec.columns(x)
    nominal = dict(zip(FIELDS, props[0]))
    if spec.uses_mu:
        base = spec.base_values()
        mu = base["mu"] if "mu" in base else spec.input("mu").dist.median()
        nominal.pop("lam_bar")
        nominal["mu"] = mu
    nominal["gz"] = forcing[0, 0] / G0
    end = pulse_end_time(spec.unit_pulse)
    if end is not None:
        nominal["duration"] = end * forcing[0, 1]
    order = [f for f in FIELDS if f in nominal] + [
        k for k in ("mu", "gz", "duration") if k in nominal
    ]
    names = [k for k in order if k in spec.names and nominal[k] != 0]
    return names, {k: float(v) for k, v in nominal.items()}


def local_sensitivity(spec: Spec, *, channels=LOCAL_CHANNELS) -> LocalSensitivity:
    """Normalized sensitivities of ``spec``'s outputs and of the time histories of
    ``channels`` to each of the spec's uncertain inputs, at the nominal point (see the
    module docstring); what the spec fixes is held at its value, not differentiated. One
    forward solve carries the tangents of every input. Raises ``SolveError`` when the
    nominal solve fails."""
    names, point = _local_inputs(spec)
    nominal = {k: point[k] for k in names}
    settings = spec.model
    options = settings.options.replace(adjoint=dfx.ForwardMode())
    shape = spec.unit_pulse
    end0 = pulse_end_time(shape)
    theta0 = jnp.log(jnp.asarray([nominal[k] for k in names], dtype=float))
    d_derived = spec.d_derived
    model_outs = [k for k in spec.outputs if k != "dri"]

    def build(theta):
        v = {k: jnp.asarray(x) for k, x in point.items()}
        v.update({k: jnp.exp(theta[i]) for i, k in enumerate(names)})
        vals = {f: v.get(f, jnp.asarray(0.0)) for f in FIELDS}
        if d_derived:
            vals["d"] = point["d"] * v["r"] / point["r"]  # d follows r, as in the Monte Carlo
        if "mu" in v:
            vals["lam_bar"] = vals["M"] / (v["mu"] * vals["A"] * vals["L"])
        amp = v["gz"] * G0
        if "duration" in v:
            assert end0 is not None  # only a pulse that ends has a duration
            scale = v["duration"] / end0
        else:
            scale = jnp.asarray(1.0)
        return Properties(**vals), scaled_pulse(shape, amp, scale)

    def f(theta):
        props, pulse = build(theta)
        resp = simulate(props, pulse, options=options, throw=False)
        red = peak_outputs(resp, settings.peak_window)
        scal = jnp.stack([red[k] for k in model_outs])
        ser = jnp.stack([getattr(resp, c) for c in channels])
        cens = jnp.stack([red.get(f"censored_{k}", jnp.zeros((), bool)) for k in model_outs])
        return scal, ser, resp.ok, resp.t, cens, red["valid"], red["t_invalid"]

    fj = jax.jit(lambda th: (f(th), jax.jacfwd(lambda t: f(t)[:2])(th)))
    (scal, ser, ok, t, cens, valid, t_invalid), (jscal, jser) = fj(theta0)
    if not bool(ok):
        raise SolveError("the nominal solve of the local analysis failed; check the spec")
    scal, ser, jscal, jser = (np.asarray(v) for v in (scal, ser, jscal, jser))
    elastic: dict[str, dict[str, float | None]] = {}
    values: dict[str, float] = {}
    for i, k in enumerate(model_outs):
        values[k] = float(scal[i])
        elastic[k] = {
            n: (float(jscal[i, j] / scal[i]) if scal[i] != 0 else None) for j, n in enumerate(names)
        }
    if "dri" in spec.outputs:  # linear single-DOF model: central differences in ln(input)
        t_end = settings.t_end
        values["dri"] = float(dri(build(theta0)[1], duration=np.float64(t_end))[0])
        elastic["dri"] = {n: 0.0 for n in names}
        h = 1e-4
        for j, n in enumerate(names):
            if n in ("gz", "duration"):
                e = np.zeros(len(names))
                e[j] = h
                up = float(dri(build(theta0 + e)[1], duration=np.float64(t_end))[0])
                dn = float(dri(build(theta0 - e)[1], duration=np.float64(t_end))[0])
                elastic["dri"][n] = (math.log(up) - math.log(dn)) / (2 * h)
    if spec.failure is not None:
        k = spec.failure.output
        values["load_ratio"] = values[k] / spec.median_strength()
        elastic["load_ratio"] = {**elastic[k], "strength": -1.0}
    peak = np.max(np.abs(ser), axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        sens = np.where(peak[..., None] > 0, jser / peak[..., None], 0.0)
    ranking = {
        k: sorted((n for n in v if v[n] is not None), key=lambda n: -abs(v[n] or 0.0))
        for k, v in elastic.items()
    }
    return LocalSensitivity(
        inputs=names,
        nominal_si=nominal,
        uncertain=spec.names,
        outputs_si=values,
        elasticity=elastic,
        ranking=ranking,
        t=np.asarray(t),
        channels=list(channels),
        series={c: ser[i] for i, c in enumerate(channels)},
        series_sensitivity={c: sens[i] for i, c in enumerate(channels)},
        note=_NOTE + (_NOTE_D if d_derived else ""),
        caveats=tuple(_nominal_caveats(model_outs, np.asarray(cens), bool(valid), t_invalid)),
    )


def _nominal_caveats(outputs, censored, valid: bool, t_invalid) -> list[str]:
    """The Monte Carlo's caveats (``censoring_caveat``) for the one nominal sample: its
    censored peaks, and its validity exit."""
    out = []
    names = [k for k, c in zip(outputs, censored, strict=True) if c]
    if names:
        out.append(f"{CENSORING_NOTE}: at the nominal point, " + ", ".join(names))
    if not valid:
        out.append(
            f"the nominal solve leaves the theory at {float(t_invalid) * 1e3:.4g} ms: its "
            "outputs after that time are outside the theory's validity limits"
        )
    return out
