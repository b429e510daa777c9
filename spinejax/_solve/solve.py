"""The jitted solve: diffrax over the modal system, dimensional outputs."""

from __future__ import annotations

import dataclasses
from typing import Any

import diffrax as dfx
import equinox as eqx
import jax
import jax.core
import jax.numpy as jnp
import numpy as np

from .._checks import raise_if
from .._errors import OptionError, PropertyError, PulseError, SolveError
from .._inputs.forcing import Pulse
from .._inputs.properties import PROPERTY_FIELDS, Properties, validate
from .._model.dynamics import (
    initial_state,
    vector_field,
)
from .._model.modal import assemble
from .._outputs.response import CHANNELS as CHANNELS
from .._outputs.response import SLOPE_LIMIT as SLOPE_LIMIT
from .._outputs.response import STRAIN_LIMIT as STRAIN_LIMIT
from .._outputs.response import Response
from .exact import solve_exact
from .options import SolveOptions, check_for_model
from .outputs import outputs, tail_recovery
from .packed import solve_packed
from .programs import Program
from .tangent import integrate


def _solve_core(props, pulse, opts: SolveOptions):
    """One solve under the options ``opts`` of ``_prepare`` (the whole object: its static
    fields shape the program, its save times, initial shape and tolerances are traced)."""
    if not opts.kinematics.modal:  # the exact chain: its own state and channels
        return solve_exact(props, pulse, opts)
    modal = assemble(props, opts.config, opts.initial_shape, **opts.components)
    tunit = props.time_unit
    args = (modal, pulse, tunit, props.accel_unit)
    ys, result, num_steps = integrate(
        vector_field, args, initial_state(modal), opts, pulse=pulse, tunit=tunit
    )
    return outputs(props, modal, pulse, ys, result, num_steps, opts)


# the single solve: stored and reused across runs inside programs.program_cache (the CLI)
_solve_program = Program("solve", _solve_core)
_solve_jit = _solve_program.jit


@eqx.filter_jit
def _solve_batch_jit(props, pulse, opts, pulse_axis, chunk, reduce=None):
    def one(p, pu):
        resp = _solve_core(p, pu, opts)
        return resp if reduce is None else reduce(resp)

    if chunk is None:  # batched fields have one axis, shared ones none
        props_axes = jax.tree_util.tree_map(lambda v: 0 if jnp.ndim(v) == 1 else None, props)
        return jax.vmap(one, in_axes=(props_axes, pulse_axis))(props, pulse)
    # lax.map over the batched fields (chunks of `chunk` samples vmapped together)
    dyn, shared = eqx.partition(props, lambda v: jnp.ndim(v) == 1)
    xs = (dyn, pulse if pulse_axis == 0 else None)

    def body(x):
        d, pu = x
        return one(eqx.combine(d, shared), pulse if pu is None else pu)

    return jax.lax.map(body, xs, batch_size=None if chunk == 1 else chunk)


def _solve_one_pack(props, pulse, opts, pulse_axis):
    ys, result, num_steps, modal, modal_axes, props_axes = solve_packed(
        props, pulse, opts, pulse_axis
    )

    def one(p, m, pu, y):
        return outputs(p, m, pu, y, result, num_steps, opts)

    return jax.vmap(one, in_axes=(props_axes, modal_axes, pulse_axis, 0))(props, modal, pulse, ys)


@eqx.filter_jit
def _solve_packed_jit(props, pulse, opts, pulse_axis, pack=None, reduce=None):
    """The batch as one system (``pack`` None), or ``lax.map`` over packs of ``pack``
    samples, each one system: the batch is padded to a multiple of ``pack`` by repeating
    its last sample, and the padding cut off the outputs. ``reduce``: applied to each
    sample's ``Response`` inside the pack (as ``batch_solve``'s)."""

    def solve(p, pu):
        resp = _solve_one_pack(p, pu, opts, pulse_axis)
        return resp if reduce is None else jax.vmap(reduce)(resp)

    if pack is None:
        return solve(props, pulse)
    dyn, shared = eqx.partition(props, lambda v: jnp.ndim(v) == 1)
    n = jnp.shape(jax.tree_util.tree_leaves(dyn)[0])[0]
    m = -(-n // pack) * pack

    def packs(v):
        v = jnp.concatenate([v, jnp.repeat(v[-1:], m - n, axis=0)])
        return v.reshape((m // pack, pack) + v.shape[1:])

    xs = (jax.tree_util.tree_map(packs, dyn), None)
    if pulse_axis == 0:
        xs = (xs[0], jax.tree_util.tree_map(packs, pulse))

    def body(x):
        d, pu = x
        return solve(eqx.combine(d, shared), pulse if pu is None else pu)

    out = jax.lax.map(body, xs)
    return jax.tree_util.tree_map(lambda v: v.reshape((m,) + v.shape[2:])[:n], out)


#: How ``simulate_batch`` steps a batch: 'per-sample' (each sample its own adaptive solve,
#: vmapped or in chunks) or 'shared' (the batch, or each pack of ``chunk``, as one system,
#: ``_solve.packed``).
STEPPINGS = ("auto", "per-sample", "shared")


def compile_count() -> int:
    """How many programs ``simulate`` and ``simulate_batch`` have compiled in this process.

    New property values, pulses of the same kind and new tolerances or save times of the
    same length reuse a program; new mode counts, solvers or output shapes compile a new
    one. Tests and benchmarks read this to prove that nothing recompiles."""
    return sum(f._cached._cache_size() for f in (_solve_jit, _solve_batch_jit, _solve_packed_jit))


def serial_is_faster(devices=None) -> bool:
    """Whether adaptive solves run faster one sample at a time than vmapped on ``devices``
    (default: JAX's default backend): true on CPUs (see ``batch_chunk``). The one place this
    choice is made, for ``simulate_batch`` and the Monte Carlo engine alike."""
    if devices is None:
        return jax.default_backend() == "cpu"
    return all(d.platform == "cpu" for d in devices)


#: Properties whose batching gives every sample its own axial quadrature matrices.
AXIAL_MATRIX_PROPERTIES = ("lam_bar", "L", "r")


#: The smallest batch ``default_stepping`` packs into one system (one sample gains nothing).
MIN_SHARED_BATCH = 16


def default_stepping(props: Properties | None = None, devices=None) -> str:
    """The stepping ``simulate_batch`` uses for 'auto': 'shared' (the batch as one system)
    on CPUs for a batch of at least ``MIN_SHARED_BATCH`` samples in which none of
    ``AXIAL_MATRIX_PROPERTIES`` is batched (every quadrature matrix is then one matrix for
    the batch); 'per-sample' otherwise, and on accelerators (not measured there yet).
    Measured on a 2-core CPU (``benchmarks/stepping.py``, docs/performance.md): with
    lam_bar, L, r shared, shared stepping is 1.5-2.0x per-sample at batch 16 to 1,000 and
    0.8x at batch 1; with lam_bar varying it is 1.15x at 100 but 0.7x at 1,000 (the
    per-sample axial matrices stream from memory at every stage)."""
    if not serial_is_faster(devices) or props is None:
        return "per-sample"
    leaves = [v for v in jax.tree_util.tree_leaves(props) if jnp.ndim(v) == 1]
    if not leaves or jnp.shape(leaves[0])[0] < MIN_SHARED_BATCH:
        return "per-sample"
    if any(jnp.ndim(getattr(props, k)) == 1 for k in AXIAL_MATRIX_PROPERTIES):
        return "per-sample"
    return "shared"


def batch_chunk(n: int, chunk: int | str | None = "auto") -> int | None:
    """How many samples ``simulate_batch`` solves together under vmap (None: all of them).

    'auto': one at a time on a CPU, the whole batch on an accelerator. On a CPU a vmapped
    adaptive solve is slower per sample than a single one (benchmarks/profile_solve.py):
    every sample waits for the batch's slowest, each step selects over the whole batch, and
    the per-sample axial quadrature matrices (lam_bar varies) stream from memory at every
    stage; the CPU's parallelism is better used by one solve per device (XLA_FLAGS=
    --xla_force_host_platform_device_count, as `spinejax mc` does)."""
    if chunk == "auto":
        return 1 if serial_is_faster() else None
    if chunk is None:
        return None
    if not (isinstance(chunk, int) and chunk >= 1):
        raise OptionError(f"chunk: got {chunk!r}, expected a positive integer, None or 'auto'")
    return None if chunk >= n else chunk


def _options(options: SolveOptions | None, changes: dict[str, Any]) -> SolveOptions:
    if options is not None and not isinstance(options, SolveOptions):
        raise OptionError(f"options: got {type(options).__name__}, expected a SolveOptions")
    return (
        (options or SolveOptions()).replace(**changes) if changes else (options or SolveOptions())
    )


def _prepare(props: Properties, opts: SolveOptions) -> SolveOptions:
    """The validated options as the jitted solve takes them, whole: the save times
    (``ts``, from ``duration`` and ``n_save`` when not given), the duration, the initial
    shape and the tolerances as arrays, traced (new values do not recompile); the static
    fields shape the program. ``n_tail`` is 0 where the tail recovery does not apply
    (``tail_recovery``: another material, cushion, exact), so its value there compiles nothing
    new."""
    validate(props, plausibility=False)  # its construction warned already
    check_for_model(props, opts)
    if opts.n_tail and not tail_recovery(opts):
        # the program's own copy, past SolveOptions.replace's accuracy rule: the
        # discretisation an accuracy chose stays as it is (the reports read the caller's)
        opts = dataclasses.replace(opts, accuracy=None, n_tail=0)
    dtype = jnp.result_type(props.E)
    traced = (
        opts.save_times(),
        jnp.asarray(opts.duration, dtype),
        None if opts.initial_shape is None else jnp.asarray(opts.initial_shape),
        jnp.asarray(opts.rtol, dtype),
        jnp.asarray(opts.atol, dtype),
    )
    # tree_at, not replace: these fields were checked when opts was made (as numbers)
    return eqx.tree_at(
        lambda o: (o.ts, o.duration, o.initial_shape, o.rtol, o.atol),
        opts,
        traced,
        is_leaf=lambda x: x is None,
    )


def simulate(
    props: Properties,
    pulse: Pulse,
    *,
    options: SolveOptions | None = None,
    throw: bool = True,
    **changes: Any,
) -> Response:
    """Solve the curved-column response to a base acceleration pulse.

    The paper's equations (1)-(4) (docs/model.md) in modal form, integrated
    by diffrax. Args:
        props: ``Properties`` (SI). Scalars; for batches use ``simulate_batch``.
        pulse: base acceleration a(t) [m/s^2] (``constant``, ``half_sine``, ``trapezoid``,
            ``Tabulated``).
        options: a ``SolveOptions`` (default ``SolveOptions()``: 40 ms saved at 401 points,
            32 axial / 32 bending modes, pinned ends, Dopri8 at rtol 1e-8).
        **changes: any ``SolveOptions`` field by name, applied on top of ``options``
            (``duration="20 ms", n_bending=16``, ...).
        throw: raise when the solve fails, saying why (the step limit, a non-finite state,
            another diffrax failure); False: return the failed ``Response`` (``ok`` False,
            ``result`` diffrax's code). With concrete inputs a ``SolveError``. Under
            ``jit``, ``grad`` or ``vmap`` (traced inputs) the check is in the program, as
            ``diffrax.diffeqsolve(throw=True)``'s is: equinox's runtime error with the same
            message (under ``vmap``, if any sample fails), raised when the channels are
            used; with ``EQX_ON_ERROR=nan`` the channels become NaN instead (``ok`` and
            ``result`` say why) and the program holds no host callback (``_checks``).

    Returns a ``Response`` with the channels of ``CHANNELS`` (SI) at the saved times, each
    of shape (T,).
    """
    _check_arguments(props, pulse, batch=False)
    opts = _options(options, changes)
    end = _concrete_end(opts)
    if end is not None and not any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves(pulse)):
        pulse.check_against(end * 1e-3)  # a table in the wrong time unit, say
    try:
        resp = _solve_program(props, pulse, _prepare(props, opts))
    except TypeError as e:
        if "custom_vjp" not in str(e):
            raise
        raise OptionError(
            "adjoint: forward-mode differentiation (jax.jacfwd, jax.jvp) of simulate needs "
            "a forward-mode adjoint; the default, reverse mode's RecursiveCheckpointAdjoint, "
            "supports jax.grad and jax.jacrev only. Pass "
            "options=SolveOptions(adjoint=sj.ForwardSensitivity()) (or diffrax.ForwardMode())"
        ) from e
    if not throw:
        return resp
    if isinstance(resp.ok, jax.core.Tracer):
        return _raise_if_failed(resp, max_steps=opts.max_steps, end=_concrete_end(opts))
    check(resp, max_steps=opts.max_steps)
    return resp


def simulate_batch(
    props: Properties,
    pulse: Pulse,
    *,
    options: SolveOptions | None = None,
    pulse_axis: int | None = None,
    chunk: int | str | None = "auto",
    stepping: str = "auto",
    **changes: Any,
) -> Response:
    """``simulate`` over a batch of properties: each field of ``props`` is either a
    scalar (shared by the batch) or has one leading batch axis of size B, the same for all
    batched fields; ``pulse`` is shared, or batched too with ``pulse_axis=0``.

    Keep the fields that do not vary as scalars: quantities that depend only on them are
    then computed once for the batch (with lam_bar and L shared, every quadrature matrix is
    one matrix and the right-hand side runs as matrix-matrix products).

    ``chunk``: samples solved together under vmap, the batch going through ``lax.map`` in
    chunks of that size; None vmaps the whole batch; 'auto' (default) is 1 on a CPU and the
    whole batch on an accelerator (see ``batch_chunk``). Results do not depend on it beyond
    round-off.

    ``stepping``: 'per-sample' (each sample its own adaptive step sequence, as above),
    'shared' (the batch as one system under one step-size controller whose norm is the
    worst sample's, so each sample meets its tolerance; the stages are matrix-matrix
    products over the batch; see ``_solve.packed``), or 'auto' (default: ``default_stepping``).
    With 'shared', an integer ``chunk`` is the size of the packs solved as one system each
    (in turn, under ``lax.map``; the last pack padded by repeating the last sample), and
    'auto' or None the whole batch as one ('auto' stepping that picks shared: the whole
    batch). A sample's steps then depend on its pack-mates, so its result moves within the
    tolerance with the packing, and a pack shares one step count and one ``result``: a
    pack that reaches ``max_steps`` fails as a whole (a non-finite sample is frozen and
    fails alone).

    Never raises for a failed sample: each sample's ``ok`` (shape (B,)) and ``result`` say
    whether it succeeded; a failed or non-finite sample does not touch the others (with
    shared stepping, see above: the step limit is the pack's). Channels
    have shape (B, T). ``options`` and ``**changes`` as for ``simulate``."""
    _check_arguments(props, pulse, batch=True)
    shapes = {k: jnp.shape(getattr(props, k)) for k in PROPERTY_FIELDS}
    batched = {s for s in shapes.values() if s != ()}
    if any(len(s) > 1 for s in shapes.values()) or len(batched) != 1:
        shown = ", ".join(f"{k} {s}" for k, s in shapes.items() if s != ()) or "all scalar"
        raise PropertyError(
            "props: simulate_batch expects each property either scalar or with one leading "
            f"batch axis of the same size (at least one batched), got {shown}; for one "
            "column call simulate(props, pulse)"
        )
    if pulse_axis not in (None, 0):
        raise OptionError(
            f"pulse_axis: got {pulse_axis!r}, expected None (one pulse for the batch) or 0 "
            "(a pulse per sample, batch axis first)"
        )
    if stepping not in STEPPINGS:
        raise OptionError(f"stepping: got {stepping!r}, expected one of {list(STEPPINGS)}")
    (n,) = batched.pop()
    return batch_solve(
        props,
        pulse,
        _options(options, changes),
        n,
        pulse_axis=pulse_axis,
        chunk=chunk,
        stepping=stepping,
    )


def batch_solve(
    props: Properties,
    pulse: Pulse,
    opts: SolveOptions,
    n: int,
    *,
    pulse_axis: int | None,
    chunk: int | str | None,
    stepping: str,
    reduce=None,
):
    """``simulate_batch`` after its argument checks (``n`` samples), with ``reduce``: a
    function of one sample's ``Response`` (traceable; its outputs are returned, batched,
    in the Response's place), applied inside the loop over samples or packs, so a batch
    never holds every sample's time histories at once (the Monte Carlo engine's peaks)."""
    prepared = _prepare(props, opts)
    # packs only where shared stepping is asked for with an integer chunk ('auto' stepping
    # that picks shared keeps the whole batch as one system, whatever the chunk)
    pack = batch_chunk(n, chunk) if stepping == "shared" and chunk != "auto" else None
    chunk = batch_chunk(n, chunk)  # validated whichever stepping is used
    if not opts.kinematics.modal:  # the packed system is the modal one
        if stepping == "shared":
            raise OptionError(
                "stepping: got 'shared' with kinematics='exact', expected 'auto' or "
                "'per-sample' (the batch-as-one-system path is the modal model's)"
            )
        stepping = "per-sample"
    if (default_stepping(props) if stepping == "auto" else stepping) == "shared":
        return _solve_packed_jit(props, pulse, prepared, pulse_axis, pack, reduce)
    return _solve_batch_jit(props, pulse, prepared, pulse_axis, chunk, reduce)


def _check_arguments(props: Any, pulse: Any, *, batch: bool) -> None:
    """Refuse what ``simulate`` / ``simulate_batch`` cannot take, saying what to pass
    instead (before anything is traced)."""
    if not isinstance(props, Properties):
        raise PropertyError(
            f"props: got {type(props).__name__}, expected a spinejax.Properties "
            "(Properties.paper_1970(), Properties.create(E='10000 psi', ...))"
        )
    if not isinstance(pulse, Pulse):
        raise PulseError(
            f"pulse: got {type(pulse).__name__} {pulse!r:.40}, expected a spinejax pulse: "
            "sj.constant(20) (20 G held), sj.half_sine(20, '100 ms') (20 G for 100 ms), "
            "sj.trapezoid(gz, rise, plateau, fall) or "
            "sj.Tabulated.from_arrays(times, accel)"
        )
    if not batch:
        shaped = {k: jnp.shape(getattr(props, k)) for k in PROPERTY_FIELDS}
        shaped = {k: s for k, s in shaped.items() if s != ()}
        if shaped:
            shown = ", ".join(f"{k} has shape {s}" for k, s in shaped.items())
            raise PropertyError(
                f"props: {shown}; simulate solves one column (every property a scalar). "
                "For a batch of properties call simulate_batch(props, pulse): each field "
                "scalar or with one leading batch axis"
            )


_STEP_LIMIT = int(dfx.RESULTS.max_steps_reached._value)


def _failure_reasons(
    max_steps: int | None, end_ms: float | None = None, last_ms: float | None = None
) -> list[str]:
    """Why a solve failed, by its diffrax result code (``Response.result``): the step
    limit, another diffrax failure, and at code 0 (diffrax succeeded, an output is not
    finite) the non-finite state. ``end_ms``: the last save time [ms]; ``last_ms``: the
    last saved time with finite outputs [ms]; each said where known (concrete). The one
    wording of ``SolveError`` (``check``) and of the in-program check (``simulate``)."""
    upto = "the last save time" if end_ms is None else f"t = {end_ms:.4g} ms"
    reached = "" if last_ms is None else f" (last saved time reached {last_ms:.4g} ms)"
    at = "" if last_ms is None else f" (last saved time {last_ms:.4g} ms)"
    after = "" if last_ms is None else f" after {last_ms:.4g} ms"
    msgs = [f"solve failed with diffrax result code {i}{at}" for i in range(len(dfx.RESULTS))]
    msgs[0] = (
        f"non-finite state: the solution became NaN/inf{after}; the response has left the "
        "range the model can represent (check the properties and the pulse)"
    )
    msgs[_STEP_LIMIT] = (
        f"step limit reached: max_steps={max_steps} steps were not enough to reach {upto}"
        f"{reached}; raise max_steps, loosen rtol, or shorten the duration"
    )
    return msgs


def _concrete_end(opts: SolveOptions) -> float | None:
    """The last save time [ms] where the options hold it concretely (not traced)."""
    if isinstance(opts.ts, jax.core.Tracer) or isinstance(opts.duration, jax.core.Tracer):
        return None
    return opts.t_end * 1e3


def _raise_if_failed(resp: Response, *, max_steps: int, end: float | None) -> Response:
    """``resp`` with the check of a traced single solve attached to its channels: equinox's
    runtime error saying why (``_failure_reasons``) where ``ok`` is False, in equinox's mode
    (``_checks.raise_if``). ``ok``, ``result`` and ``num_steps`` are left as they are."""
    channels, flags = eqx.partition(resp, eqx.is_inexact_array)
    checked = raise_if(channels, ~resp.ok, resp.result, _failure_reasons(max_steps, end))
    return eqx.combine(checked, flags)


def check(resp: Response, *, max_steps: int | None = None) -> None:
    """Raise ``SolveError`` saying why when a (single) solve with a concrete ``ok`` failed
    (its channels may be traced: under ``jax.grad`` the last finite time is then not
    said)."""
    if bool(resp.ok):
        return
    code = int(resp.result)
    traced = [isinstance(v, jax.core.Tracer) for v in (resp.midspan_deflection, resp.base_force)]
    end = last = None
    if not isinstance(resp.t, jax.core.Tracer):
        t = np.asarray(resp.t)
        end = t[-1] * 1e3
        if not any(traced):
            good = np.isfinite(np.asarray(resp.midspan_deflection)) & np.isfinite(
                np.asarray(resp.base_force)
            )
            last = t[good][-1] * 1e3 if good.any() else 0.0
    reasons = _failure_reasons(max_steps, end, last)
    if not 0 <= code < len(reasons):
        raise SolveError(f"solve failed with diffrax result code {code}")
    raise SolveError(reasons[code])
