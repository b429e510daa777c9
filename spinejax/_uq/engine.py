"""The sample engine: jit(shard_map(simulate_batch)) over every device, and the table of a
batch's inputs, outputs and diagnostics. The per-device solve is ``simulate_batch``'s, so
its one-at-a-time / vmap / shared-stepping policy is the one place that choice is made."""

from __future__ import annotations

import concurrent.futures
import contextvars
import functools
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from .._dri import dri
from .._inputs.forcing import Pulse
from .._inputs.properties import Properties
from .._outputs.response import STRAIN_LIMIT, Response
from .._solve.solve import batch_solve, serial_is_faster
from .pulses import scaled_pulse
from .spec import FIELDS, OUTPUTS, McSettings, Spec

# Columns of the sample table after the outputs, in this order.
_DIAGNOSTICS = (
    "load_ratio",
    "exceeds",
    "ok",
    "valid",
    "result",
    "num_steps",
    "slope_exceeded",
    "strain_exceeded",
    "t_invalid",
    "window_end",
    "censored",
    "censored_reason",
)


# Series-peak outputs: name -> (Response channel, sign): the peak of sign * channel over
# the window (sign -1: the least value, returned as such).
_SERIES_PEAKS = {
    "peak_stress_total": ("midspan_stress_total", 1.0),
    "peak_stress_bending": ("midspan_stress_bending", 1.0),
    "peak_stress_axial": ("midspan_stress_axial", 1.0),
    "peak_max_stress": ("max_stress", 1.0),
    "peak_max_stress_anterior": ("max_stress_anterior", 1.0),
    "peak_max_stress_posterior": ("max_stress_posterior", 1.0),
    "peak_max_tensile_stress": ("max_tensile_stress", 1.0),
    "peak_base_force": ("base_force", 1.0),
    "peak_head_force": ("head_force", 1.0),
    "min_head_force": ("head_force", -1.0),
    "peak_deflection": ("midspan_deflection", 1.0),
    "peak_slope": ("max_slope", 1.0),
    "peak_strain": ("max_strain", 1.0),
}
#: The reasons written beside a censored peak (``censored_reason`` of the sample table):
#: its window ended at the sample's validity exit (peak_window = 'valid'), or at the run's
#: end, with the output still rising.
CENSORED_AT_EXIT = "peak at validity exit, still rising"
CENSORED_AT_END = "peak at the end of the run, still rising"


def peak_outputs(resp: Response, window: str) -> dict[str, Any]:
    """The scalar outputs and diagnostics of one solve (JAX, traceable): the peaks of
    ``OUTPUTS`` over the whole window (``window='full'``) or over its part before the
    sample first left the validity range ('valid', ``Response.valid``), with ok, result,
    num_steps, ``valid`` (in the theory throughout), the slope/strain flags, the first
    invalid time [s] and the end of the window used [s].

    ``censored_<output>``: the peak is right-censored: it is at the window's last saved
    time and the output was still rising into it, so the window ended before the peak did
    (the true peak is larger). The window ends at the validity exit (``window='valid'``,
    when the sample left the theory: ``window_at_exit``) or at the run's end."""
    t = resp.t
    valid = resp.valid
    invalid = ~valid
    any_inv = jnp.any(invalid)
    if window == "valid":
        w = valid.at[0].set(True)
    else:
        w = jnp.ones_like(valid)
    neg = -jnp.inf
    last = jnp.argmax(jnp.where(w, t, neg))  # index of the window's end
    out: dict[str, Any] = {}
    for name, (channel, sign) in _SERIES_PEAKS.items():
        x = sign * getattr(resp, channel)
        k = jnp.argmax(jnp.where(w, x, neg))
        out[name] = sign * x[k]
        rising = x[last] > x[jnp.maximum(last - 1, 0)]
        out[f"censored_{name}"] = (k == last) & rising & (last > 0)
    st = resp.midspan_stress_total
    k = jnp.argmax(jnp.where(w, st, neg))
    km = jnp.argmax(jnp.where(w, resp.max_stress, neg))
    sb, sa = resp.midspan_stress_bending[k], resp.midspan_stress_axial[k]
    out.update(
        bending_share=jnp.abs(sb) / (jnp.abs(sa) + jnp.abs(sb)),
        t_peak_stress=t[k],
        t_peak_max_stress=t[km],
        x_peak_max_stress=resp.max_stress_x[km],
        ok=resp.ok,
        result=resp.result,
        num_steps=resp.num_steps,
        valid=resp.ok & jnp.all(valid),
        slope_exceeded=jnp.any(resp.max_slope > resp.slope_limit),
        strain_exceeded=jnp.any(resp.max_strain > STRAIN_LIMIT),
        t_invalid=jnp.where(any_inv, t[jnp.argmax(invalid)], jnp.nan),
        window_end=t[last],
        window_at_exit=any_inv if window == "valid" else jnp.zeros((), bool),
    )
    return out


#: The most samples a device solves as one system at a time under ``stepping = "shared"``
#: (``McSettings``; fewer where its share of the chunk is smaller). Measured on this
#: project's 2-core CPU (uq/paper_20g.toml, 41 saves, 2 devices; docs/performance.md):
#: 1.06-1.57x the one-at-a-time engine at accuracy 3e-3 and 1e-3; the whole local batch as
#: one system (every sample stepping at the worst one's pace) was slower than packs of 128
#: from ~512 samples a device on. Every property is batched here (the engine does not know
#: which the spec fixes), so each sample keeps its own axial matrices.
SHARED_PACK = 128


def _local_batch(settings: McSettings, P, F, pulse, *, serial: bool):
    """One device's samples: property matrix (b, F), forcing (b, 2) -> ``peak_outputs``
    of each, arrays (b,). The solve is ``simulate_batch``'s (``batch_solve``: its
    per-sample or shared stepping; one at a time on a CPU, vmapped on an accelerator:
    ``serial_is_faster``), each sample's Response reduced to its peaks inside the loop."""
    props = Properties(**{f: P[:, i] for i, f in enumerate(FIELDS)})
    pulses = jax.vmap(lambda f: scaled_pulse(pulse, f[0], f[1]))(F)
    if settings.stepping == "shared":
        chunk = SHARED_PACK
    else:
        chunk = 1 if serial else None
    return batch_solve(
        props,
        pulses,
        settings.options,
        P.shape[0],
        pulse_axis=0,
        chunk=chunk,
        stepping=settings.stepping,
        reduce=functools.partial(peak_outputs, window=settings.peak_window),
    )


@functools.lru_cache(maxsize=32)
def _sharded(settings: McSettings, devices: tuple):
    mesh = Mesh(np.asarray(devices, dtype=object), ("samples",))
    local = functools.partial(_local_batch, settings, serial=serial_is_faster(devices))
    fn = jax.shard_map(
        local,
        mesh=mesh,
        in_specs=(PartitionSpec("samples"), PartitionSpec("samples"), PartitionSpec()),
        out_specs=PartitionSpec("samples"),
        check_vma=False,  # diffrax's while loops; each device runs its own loop to its end
    )
    return jax.jit(fn), mesh


class Engine:
    """Evaluates batches of samples on every device JAX sees (or the ``devices`` given).

    The batch is padded to a multiple of the device count (and to ``pad_to``, so every
    chunk has one shape and compiles once) by repeating its last sample; the padding is cut
    off again. Multi-host (after ``jax.distributed.initialize()``): every process passes the
    same full batch, each device gets its slice, and the outputs are gathered to every
    process.
    """

    def __init__(self, settings: McSettings, devices=None):
        self.settings = settings
        self.devices = tuple(jax.devices() if devices is None else devices)
        self.ndev = len(self.devices)
        self.fn, self.mesh = _sharded(settings, self.devices)

    def padded_size(self, b: int, pad_to: int | None = None) -> int:
        b = max(b, pad_to or 0)
        return -(-b // self.ndev) * self.ndev

    def info(self) -> dict[str, Any]:
        """Device count, platform and kind, and the number of processes (for the files)."""
        return {
            "count": self.ndev,
            "platform": self.devices[0].platform,
            "kind": self.devices[0].device_kind,
            "processes": jax.process_count(),
        }

    def __call__(
        self, props: np.ndarray, forcing: np.ndarray, pulse: Pulse, *, pad_to: int | None = None
    ) -> dict[str, np.ndarray]:
        """Property matrix (b, F) [SI], forcing (b, 2) [amplitude m/s^2, time scale] and
        the unit pulse shape -> ``peak_outputs`` of every sample, numpy arrays (b,)."""
        b = props.shape[0]
        bp = self.padded_size(b, pad_to)
        dtype = np.float32 if self.settings.dtype == "float32" else np.float64
        P = np.concatenate([props, np.repeat(props[-1:], bp - b, axis=0)]).astype(dtype)
        F = np.concatenate([forcing, np.repeat(forcing[-1:], bp - b, axis=0)]).astype(dtype)
        sh = NamedSharding(self.mesh, PartitionSpec("samples"))
        Pg = jax.make_array_from_callback(P.shape, sh, lambda idx: P[idx])
        Fg = jax.make_array_from_callback(F.shape, sh, lambda idx: F[idx])
        pulse = jax.tree_util.tree_map(lambda v: jnp.asarray(v, dtype), pulse)
        out = self.fn(Pg, Fg, pulse)
        if jax.process_count() > 1:
            from jax.experimental import multihost_utils

            out = multihost_utils.process_allgather(out, tiled=True)
        return {k: np.asarray(v)[:b] for k, v in out.items()}


@eqx.filter_jit
def _dri_batch(pulse, amps, scales, t_end):
    # t_end: a NumPy float (SI by the unit rule), traced here: a new window never recompiles
    return jax.vmap(lambda a, s: dri(scaled_pulse(pulse, a, s), duration=t_end)[0])(amps, scales)


def dri_values(spec: Spec, forcing: np.ndarray) -> np.ndarray:
    """DRI [G] of each sample's pulse (one solve when the forcing is fixed)."""
    shape = spec.unit_pulse
    t_end = spec.model.t_end
    if not any(i.group == "forcing" for i in spec.inputs):
        pulse = scaled_pulse(shape, forcing[0, 0], forcing[0, 1])
        return np.full(forcing.shape[0], float(dri(pulse, duration=np.float64(t_end))[0]))
    return np.asarray(_dri_batch(shape, forcing[:, 0], forcing[:, 1], t_end))


def primary_output(spec: Spec) -> str:
    """The output whose censoring the ``censored`` column reports: the failure
    criterion's, else the spec's first."""
    return spec.failure.output if spec.failure is not None else spec.outputs[0]


def evaluate_samples(
    spec: Spec, x: np.ndarray, *, engine: Engine | None = None, pad_to: int | None = None
) -> dict[str, np.ndarray]:
    """Inputs (n, D) (SI; G for gz) -> every sample's outputs and diagnostics: numpy
    arrays (n,) keyed by output name, ``load_ratio``/``exceeds`` with a failure criterion,
    ``prop_<name>`` (every property used), ``amplitude``/``time_scale`` of the pulse,
    ``censored_<output>`` of the spec's peak outputs and ``censored``/``censored_reason``
    of the ``primary_output``."""
    engine = engine or Engine(spec.model)
    props, forcing, strength = spec.columns(x)
    spec.check_samples(props)
    # The DRI (its own program) beside the solves: on a cold start its trace and compile
    # overlap theirs (XLA compiles without holding the GIL). The thread runs in this
    # context (the CLI's program cache is a context variable).
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        dri_out = pool.submit(contextvars.copy_context().run, dri_values, spec, forcing)
        out = engine(props, forcing, spec.unit_pulse, pad_to=pad_to)
        out["dri"] = dri_out.result()
    for name in [k for k in out if k.startswith("censored_")]:
        if name[len("censored_") :] not in spec.outputs:
            out.pop(name)
    main = primary_output(spec)
    cens = np.asarray(out.get(f"censored_{main}", np.zeros(len(x), bool)), bool)
    at_exit = np.asarray(out.pop("window_at_exit"), bool)
    out["censored"] = cens
    out["censored_reason"] = np.where(
        cens, np.where(at_exit, CENSORED_AT_EXIT, CENSORED_AT_END), ""
    )
    if spec.failure is not None:
        assert strength is not None
        load = out[spec.failure.output]
        out["load_ratio"] = load / strength
        out["exceeds"] = load > strength
    for i, f in enumerate(FIELDS):
        out[f"prop_{f}"] = props[:, i]
    out["amplitude"] = forcing[:, 0]
    out["time_scale"] = forcing[:, 1]
    return out


def _column_order(k: str):
    order = list(OUTPUTS) + list(_DIAGNOSTICS)
    return (order.index(k) if k in order else len(order), k)


def sample_table(spec: Spec, x: np.ndarray, out: dict[str, np.ndarray], start: int = 0):
    """A pandas DataFrame: sample index, the uncertain inputs (by name, SI / G), every
    property used (``prop_*``), the outputs and the diagnostics, with ``valid`` (ok and in
    the theory throughout: ``Response.valid`` at every saved time)."""
    import pandas as pd

    n = x.shape[0]
    cols: dict[str, Any] = {"sample": np.arange(start, start + n, dtype=np.int64)}
    for k, name in enumerate(spec.names):
        cols[name] = x[:, k]
    for k in sorted(out, key=_column_order):
        cols[k] = out[k]
    df = pd.DataFrame(cols)
    for k in ("ok", "valid", "slope_exceeded", "strain_exceeded", "exceeds", "censored"):
        if k in df:
            df[k] = df[k].astype(bool)
    for k in [c for c in df if c.startswith("censored_") and c != "censored_reason"]:
        df[k] = df[k].astype(bool)
    for k in ("result", "num_steps"):
        df[k] = df[k].astype(np.int64)
    return df
