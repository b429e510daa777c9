"""Exact kinematics (``kinematics='exact'``): the column as a planar extensible elastica.

The moderate-rotation model (``_model.modal``) expands the kinematics in the slope; past 0.5 rad
its base force is off by up to 35 % and its fibre stresses by up to 24 % of peak on the
paper's 20 G case (docs/model.md, *How far the moderate-rotation theory holds*, measured against
the numpy reference ``tests/reference_elastica.py``). This module is the same
geometrically exact rod as that reference, written in JAX so that it is an option of every
job (``simulate``, batches, fits, Monte Carlo, the CLI): slower, differentiable, and
without the slope expansion.

Continuum model (Kirchhoff extensible elastica, the reference's module docstring): material
coordinate s = arc length of the stress-free bow y0 = Y0 sin(pi x / L), 0 <= s <= S,
position r(s, t) = (X, Y), stretch nu = |r_s|, tangent angle theta, and (non-dimensional:
length r, time r / c, force A E, so EA = 1, EI = 1 since I = A r^2, mass per unit length 1)

    N = nu - 1 (tension > 0),   m = theta_s - kappa0,   r_tt = n_s  (0 < s < S),
    V = int [ (nu - 1)^2 / 2 + (theta_s - kappa0)^2 / 2 ] ds,
    T = int |r_t|^2 / 2 ds + lam |r_t(S)|^2 / 2,

pinned ends (m = 0), the base at X = U_b(t) (U_b'' = a), Y = 0 at both ends, the end mass
lam sliding along the axis: lam X_tt(S) = -n_x(S). Exact in the rotations and the stretch;
what it shares with the moderate-rotation model is the section law (sigma = P / A +- E d
kappa, the paper's) and the linear elastic material. Shear and rotary inertia are left out,
as in the paper (the shear correction is O((r / L)^2) ~ 1e-3 at L / r = 34).

Discretisation (second order, the reference's): N straight segments between nodes at
equal arc-length spacing h = S / N on the bow; stretch springs (l_j / l0_j - 1)^2 l0_j / 2,
bending springs (phi_i - phi0_i)^2 / (2 hbar_i) on the exact turning angles phi_i =
atan2(t_{i-1} x t_i, t_{i-1} . t_i) at the interior nodes, lumped masses hbar_i (interior),
l0_0 / 2 (base) and l0_{N-1} / 2 + lam (head). The node forces are the exact gradient of
that energy (segment forces G_j = N_j t_j + (M_j - M_{j+1}) n_j / l_j, f_i = G_i - G_{i-1}),
so the chain is the Euler-Lagrange system of its discrete Lagrangian and conserves
kinetic + strain energy = base work (tested). The bow's arc length s(x) is integrated by
Gauss-Legendre (48 points: the integrand is analytic, error below round-off) and inverted
by Newton's method, both traced, so every output is differentiable in L, lam_bar and Y0.

State (base frame, relative to the rest state, so the step-size control acts on the
motion, not on the positions): the nodes' axial displacements dX_1..dX_N, lateral
dY_1..dY_{N-1}, their velocities, then U_b, V_b and the base work W = int R_x V_b dt with
the base force R_x = m_0 a - G_{0,x} (compression > 0).

Cost: the explicit step is bounded by the chain's stiffest bending mode (omega ~ 4 / h^2),
so steps grow like N^2; the default 128 segments differ from 256 by at most 4.7e-3 of peak
(base force) and 5.9e-3 (mid-span stress) on the paper's 20 G case over 40 ms.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._outputs.response import Response
from .options import SolveOptions
from .outputs import build_response
from .tangent import integrate

#: Gauss-Legendre points of the bow's arc-length integral (analytic integrand: far below
#: round-off for any bow a column can have, b = pi Y0 / L < 1).
_N_ARC = 48
#: Newton steps inverting s(x) (quadratic convergence from the chord's s L / S: 6 suffice).
_N_NEWTON = 10


class Chain(eqx.Module):
    """The discrete elastica of one set of properties (non-dimensional, all traced)."""

    L: Float[Array, ""]
    lam: Float[Array, ""]
    S: Float[Array, ""]  # the bow's arc length
    s: Float[Array, " N1"]  # the nodes' reference arc length, i S / N
    X0: Float[Array, " N1"]  # the nodes' rest position on the bow
    Y0: Float[Array, " N1"]
    l0: Float[Array, " N"]  # rest lengths of the segments (the bow's chords)
    phi0: Float[Array, " N-1"]  # rest turning angles at the interior nodes
    hbar: Float[Array, " N-1"]  # mean of the adjacent rest lengths
    mass: Float[Array, " N1"]  # lumped masses, the head's with lam


def _arc_length(x, L, b):
    """s(x) = int_0^x sqrt(1 + (b cos(pi u / L))^2) du, the arc length of the bow."""
    xg, wg = np.polynomial.legendre.leggauss(_N_ARC)
    u = 0.5 * x[:, None] * (1.0 + jnp.asarray(xg, x.dtype))[None, :]
    g = jnp.sqrt(1.0 + (b * jnp.cos(jnp.pi * u / L)) ** 2)
    return 0.5 * x * (g @ jnp.asarray(wg, x.dtype))


def _turning(tx, ty):
    return jnp.arctan2(tx[:-1] * ty[1:] - ty[:-1] * tx[1:], tx[:-1] * tx[1:] + ty[:-1] * ty[1:])


def build_chain(props, n_segments: int) -> Chain:
    """The chain on the stress-free bow of ``props`` with ``n_segments`` (even) segments."""
    dtype = jnp.result_type(props.E)
    L, lam, Y0 = props.L_nd, props.lam_nd, props.Y0_nd
    b = jnp.pi * Y0 / L
    S = _arc_length(jnp.reshape(L, (1,)), L, b)[0]
    s = S * jnp.linspace(0.0, 1.0, n_segments + 1, dtype=dtype)
    x = s * (L / S)
    for _ in range(_N_NEWTON):
        x = x - (_arc_length(x, L, b) - s) / jnp.sqrt(1.0 + (b * jnp.cos(jnp.pi * x / L)) ** 2)
    x = x.at[0].set(0.0).at[-1].set(L)
    y = (Y0 * jnp.sin(jnp.pi * x / L)).at[0].set(0.0).at[-1].set(0.0)
    ex, ey = jnp.diff(x), jnp.diff(y)
    l0 = jnp.hypot(ex, ey)
    phi0 = _turning(ex / l0, ey / l0)
    hbar = 0.5 * (l0[:-1] + l0[1:])
    mass = jnp.concatenate([0.5 * l0[:1], hbar, 0.5 * l0[-1:] + lam])
    return Chain(L, lam, S, s, x, y, l0, phi0, hbar, mass)


def _split(ch: Chain, z):
    n = ch.l0.shape[0]  # N
    nq = 2 * n - 1
    return z[:n], z[n:nq], z[nq : nq + n], z[nq + n : 2 * nq], z[2 * nq :]


def _forces(ch: Chain, dX, dY):
    """Node positions (base frame), segment quantities and node forces f = -dV/dr."""
    zero = jnp.zeros((1,), dX.dtype)
    X = ch.X0 + jnp.concatenate([zero, dX])
    Y = ch.Y0 + jnp.concatenate([zero, dY, zero])
    ex, ey = jnp.diff(X), jnp.diff(Y)
    ell = jnp.hypot(ex, ey)
    tx, ty = ex / ell, ey / ell
    tension = ell / ch.l0 - 1.0
    kappa = jnp.concatenate([zero, (_turning(tx, ty) - ch.phi0) / ch.hbar, zero])  # M / EI
    shear = (kappa[:-1] - kappa[1:]) / ell
    Gx = tension * tx - shear * ty
    Gy = tension * ty + shear * tx
    fx = jnp.concatenate([Gx, zero]) - jnp.concatenate([zero, Gx])
    fy = jnp.concatenate([Gy, zero]) - jnp.concatenate([zero, Gy])
    return dict(X=X, Y=Y, ell=ell, tx=tx, ty=ty, N=tension, kappa=kappa, Gx=Gx, fx=fx, fy=fy)


def vector_field(t, z, args):
    """z' for the chain (module docstring); ``args`` = (chain, pulse, time unit, accel
    unit)."""
    ch, pulse, tunit, aunit = args
    a = pulse(t * tunit) / aunit
    dX, dY, vX, vY, (_, Vb, _) = _split(ch, z)
    f = _forces(ch, dX, dY)
    n = ch.l0.shape[0]
    ax = f["fx"][1:] / ch.mass[1:] - a  # the base frame accelerates with a
    ay = f["fy"][1:n] / ch.mass[1:n]
    base = ch.mass[0] * a - f["Gx"][0]
    return jnp.concatenate([vX, vY, ax, ay, jnp.stack([Vb, a, base * Vb])])


def _observe(ch: Chain, pulse, tunit, aunit, t, z):
    a = pulse(t * tunit) / aunit
    dX, dY, vX, vY, (Ub, Vb, W) = _split(ch, z)
    f = _forces(ch, dX, dY)
    n = ch.l0.shape[0]
    c = n // 2
    P = -f["N"]  # compression > 0, per segment
    Pn = jnp.concatenate([P[:1], 0.5 * (P[:-1] + P[1:]), P[-1:]])  # at the nodes
    vx = Vb + jnp.concatenate([jnp.zeros((1,), z.dtype), vX])
    vy = jnp.concatenate([jnp.zeros((1,), z.dtype), vY, jnp.zeros((1,), z.dtype)])
    kinetic = 0.5 * jnp.sum(ch.mass * (vx**2 + vy**2))
    strain = 0.5 * jnp.sum(ch.l0 * f["N"] ** 2) + 0.5 * jnp.sum(f["kappa"][1:-1] ** 2 * ch.hbar)
    dY_full = f["Y"] - ch.Y0
    base_force = ch.mass[0] * a - f["Gx"][0]
    return dict(
        midspan_y=f["Y"][c],
        midspan_dy=dY_full[c],
        head_u=Ub + dX[-1],
        base_u=Ub,
        base_force=base_force,
        seat_force=base_force,  # the rigid seat (a cushion is refused with this model)
        cushion_compression=jnp.zeros_like(base_force),
        head_force=ch.lam * f["fx"][-1] / ch.mass[-1],
        midspan_force=Pn[c],
        midspan_curv=f["kappa"][c],
        kinetic=kinetic,
        strain=strain,
        work=W,
        dissipated=W - kinetic - strain,  # elastic: the integrator's error only
        max_slope=jnp.max(jnp.abs(jnp.arctan2(f["ty"], f["tx"]))),
        max_strain=jnp.max(jnp.abs(f["N"])),
        dy_field=dY_full,
        P_field=Pn,
        curv_field=f["kappa"],
        axial_coords=dX,
        bending_coords=dY,
    )


def solve_exact(props, pulse, opts: SolveOptions) -> Response:
    """One solve of the chain from the stress-free bow at rest; the ``Response`` of the
    moderate-rotation model's channels (``_solve.outputs.outputs``), read off the nodes:
    mid-span is the material point s = S / 2 (x0 = L / 2), the axial force at a node the
    mean of its two segments', the curvature change the turning angle's per unit rest
    length, ``max_slope`` the largest |theta| (the tangent's angle, not tan theta), the span
    maxima over the nodes (refined in s, located at the bow's x of that material point).
    ``axial_coords`` / ``bending_coords`` hold the nodes' dX_1..dX_N / dY_1..dY_{N-1}
    (non-dimensional, per r). ``opts``: the solve's options, as ``_solve.solve._prepare`` makes
    them (save times and tolerances as arrays)."""
    dtype = jnp.result_type(props.E)
    n_segments = opts.n_segments
    ch = build_chain(props, n_segments)
    tunit, aunit = props.time_unit, props.accel_unit
    z0 = jnp.zeros(2 * (2 * n_segments - 1) + 3, dtype)
    args = (ch, pulse, tunit, aunit)
    ys, result, num_steps = integrate(vector_field, args, z0, opts, pulse=pulse, tunit=tunit)
    ts = opts.save_times()  # the array _prepare made
    ts_nd = ts.astype(dtype) / tunit
    obs = jax.vmap(lambda t, z: _observe(ch, pulse, tunit, aunit, t, z))(ts_nd, ys)
    r = props.r
    xi = np.linspace(0.0, 1.0, opts.n_field)
    x_field = props.L * jnp.asarray(xi, dtype)
    return build_response(
        props,
        pulse,
        ts,
        obs,
        result,
        num_steps,
        opts,
        kinematics="exact",
        x_field=x_field,
        stations=r * ch.s,  # the maxima located in s, then mapped to the bow's x
        to_x=lambda s: r * jnp.interp(s / r, ch.s, ch.X0),
        on_field=jax.vmap(lambda v: jnp.interp(x_field / r, ch.X0, v)),
    )
