"""The docs' verification tables, from what the tests measured
(``benchmarks/results/verification.json``, written by ``python benchmarks/verification.py``):
each row names a check, its bounds and its measured value, and the numbers are the ones the
test itself states (``measured(key, value, tol, lo)``, tests/conftest.py), so a table cannot
claim a bound its test does not hold or a value it did not measure. The row texts are here;
``docs/tables.py`` writes the tables into docs/model.md, docs/refinements.md and
docs/components.md."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE = "benchmarks/results/verification.json"


def _num(v: float) -> str:
    """Two significant digits, exponent without padding: 1.3e-9, 1e-6, 0.2, 1.94."""
    if v == 0:
        return "0"
    if 1e-2 <= abs(v) < 1e3:
        return f"{v:.2g}" if abs(v) < 1 else f"{v:.3g}"
    mant, exp = f"{v:.1e}".split("e")
    return f"{mant.removesuffix('.0')}e{int(exp)}"


class Checks:
    """The recorded checks: ``c["key"]`` the measured value as text, ``c.tol("key")`` its
    tolerance, ``c.span("prefix")`` the smallest to largest value over the keys with that
    prefix; a missing key is an error naming it (a table row without its test)."""

    def __init__(self, doc: dict):
        self.checks = doc["checks"]
        self.used: set[str] = set()

    def value(self, key: str) -> float:
        if key not in self.checks:
            raise KeyError(f"{SOURCE} has no check {key!r}: run python benchmarks/verification.py")
        self.used.add(key)
        return float(self.checks[key]["value"])

    def __getitem__(self, key: str) -> str:
        return _num(self.value(key))

    def fixed(self, key: str, digits: int = 2) -> str:
        return f"{self.value(key):.{digits}f}"

    def _bound(self, which: str, keys: tuple[str, ...]) -> str:
        for k in keys:
            self.value(k)  # a missing key is named
        bounds = {self.checks[k].get(which) for k in keys}
        if len(bounds) != 1 or None in bounds:
            raise ValueError(f"{keys}: not one stated {which} ({bounds})")
        return _num(bounds.pop())

    def tol(self, *keys: str) -> str:
        """The keys' one upper bound, as text."""
        return self._bound("tol", keys)

    def lo(self, *keys: str) -> str:
        """The keys' one lower bound, as text."""
        return self._bound("lo", keys)

    def keys(self, prefix: str, suffix: str = "") -> list[str]:
        found = [k for k in self.checks if k.startswith(prefix) and k.endswith(suffix)]
        if not found:
            raise KeyError(f"{SOURCE} has no check {prefix!r}...{suffix!r}")
        return found

    def span(self, prefix: str) -> str:
        vals = sorted(self.value(k) for k in self.keys(prefix))
        return (
            _num(vals[0])
            if _num(vals[0]) == _num(vals[-1])
            else f"{_num(vals[0])} to {_num(vals[-1])}"
        )

    def worst(self, prefix: str) -> str:
        return _num(max(self.value(k) for k in self.keys(prefix)))

    def footer(self) -> str:
        used = [self.checks[k] for k in sorted(self.used)]
        commits = sorted({c["commit"] or "not recorded" for c in used})
        machines = sorted({c["machine"] for c in used})
        return (
            f"*Measured by the tests themselves (`python benchmarks/verification.py`, `{SOURCE}`):"
            f" {'; '.join(machines)}, commit {', '.join(commits)}.*"
        )


Row = tuple[str, Callable[[Checks], str], Callable[[Checks], str]]


def _one(check: str, key: str, bound: str = "rel {}") -> Row:
    """A row of one recorded key: its upper bound written into ``bound``, its value."""
    return (check, lambda c: bound.format(c.tol(key)), lambda c: c[key])


MODEL: list[Row] = [
    _one("straight-rod axial frequencies vs roots of β tan β = 1/λ̄", "axial_frequencies"),
    _one("pinned bending frequencies (jπ/L̄)²√(EI/μA)", "pinned_bending_frequencies"),
    _one("clamped bending frequencies (4.7300…, 7.8532…, 10.9956…)", "clamped_bending_frequencies"),
    (
        "quasi-static amplification Y/Y0 = 1/(1 − P/P_cr), P = 0.5 and 0.8 P_cr",
        lambda c: (
            f"rel {c.tol('quasi_static_amplification_50pc', 'quasi_static_amplification_80pc')}"
        ),
        lambda c: f"{c['quasi_static_amplification_50pc']}, {c['quasi_static_amplification_80pc']}",
    ),
    _one("free vibration energy drift over 300 ms (large amplitude)", "free_vibration_drift"),
    _one("forced: energy − base work, paper's 20 G case", "energy_balance_20g", "{} of the work"),
    (
        "straight rod vs exact characteristics (3 reflections): plain modal forces (no tail "
        "recovery), N = 32 and 64",
        lambda c: (
            "first order in N (base force rate > "
            f"{c.lo('characteristics_plain_base_force_rate')}); head displacement rate > "
            f"{c.lo('characteristics_plain_head_displacement_rate')}, "
            f"{c.tol('characteristics_plain_head_displacement_64')} at N = 64"
        ),
        lambda c: (
            f"base force {c['characteristics_plain_base_force_32']}, "
            f"{c['characteristics_plain_base_force_64']} of peak (rate "
            f"{c.fixed('characteristics_plain_base_force_rate')}); head displacement rate "
            f"{c.fixed('characteristics_plain_head_displacement_rate')}, "
            f"{c['characteristics_plain_head_displacement_64']} at N = 64"
        ),
    ),
    (
        "same, with the closed-form tail-mode recovery (default) at N = 8 and 32",
        lambda c: (
            f"{c.tol('characteristics_tail_base_force', 'characteristics_tail_head_force')} of peak"
        ),
        lambda c: (
            f"base {c['characteristics_tail_base_force']}, "
            f"head {c['characteristics_tail_head_force']}"
        ),
    ),
    (
        "independent finite-difference solver (256 cells), 20 G, 0–40 ms, defaults (32/32): "
        "mid-span deflection, base force, mid-span total stress",
        lambda c: f"{c.tol(*c.keys('fd_defaults_'))} of peak",
        lambda c: (
            f"pinned {c.span('fd_defaults_pinned_')}; clamped {c.span('fd_defaults_clamped_')}"
        ),
    ),
    (
        "column's maximum fibre stress vs the FD solution's span-wise maximum, 20 G, 0–40 ms; "
        "its location where the maximum is well separated",
        lambda c: (
            f"{c.tol('fd_max_stress_pinned', 'fd_max_stress_clamped')} of peak; within "
            f"{c.tol(*c.keys('fd_max_stress_', '_location_cells'))} FD cells"
        ),
        lambda c: (
            f"{c['fd_max_stress_pinned']} pinned, {c['fd_max_stress_clamped']} clamped "
            "(peak at the clamp, where the FD's end curvature is first order); "
            f"{c.fixed('fd_max_stress_pinned_location_cells')} / "
            f"{c.fixed('fd_max_stress_clamped_location_cells')} cells "
            f"({c.fixed('fd_max_stress_pinned_location_in')} / "
            f"{c.fixed('fd_max_stress_clamped_location_in')} in)"
        ),
    ),
    (
        "65 refined stations vs 1025, same solve (pinned / clamped)",
        lambda c: (
            f"{c.tol('stations_pinned_max', 'stations_clamped_max')} of peak, "
            f"{c.tol('stations_pinned_location_in', 'stations_clamped_location_in')} in"
        ),
        lambda c: (
            f"{c['stations_pinned_max']} / {c['stations_clamped_max']} of peak, "
            f"{c.fixed('stations_pinned_location_in', 3)} / "
            f"{c.fixed('stations_clamped_location_in', 3)} in"
        ),
    ),
    (
        "AD gradients vs central differences (E, λ̄, Ȳ0, L̄, M, G level)",
        lambda c: f"rel {c.tol(*c.keys('grad_vs_central_difference_'))}",
        lambda c: c.span("grad_vs_central_difference_"),
    ),
    (
        "jacfwd (ForwardMode) = grad (reverse); vmap∘grad = grad∘vmap (new property values "
        "compile nothing: asserted, `tests/test_model_gradients.py`)",
        lambda c: f"rel {c.tol('jacfwd_vs_grad')}; rel {c.tol('vmap_of_grad_vs_grad_of_vmap')}",
        lambda c: f"{c['jacfwd_vs_grad']}; {c['vmap_of_grad_vs_grad_of_vmap']}",
    ),
    (
        "forward-sensitivity Jacobian (`ForwardSensitivity`) vs 4th-order central differences "
        "of rtol 1e-12 solves, constant and half-sine pulses and a 61-sample tabulated "
        "half-sine; vs jacfwd through ForwardMode",
        lambda c: (
            f"{c.tol(*c.keys('sensitivity_vs_central_difference_'))} / "
            f"{c.tol('sensitivity_vs_forward_mode')} of each column's peak"
        ),
        lambda c: (
            f"{c['sensitivity_vs_central_difference_constant']}, "
            f"{c['sensitivity_vs_central_difference_half-sine']}, "
            f"{c['sensitivity_vs_central_difference_table']} / {c['sensitivity_vs_forward_mode']}"
        ),
    ),
    (
        "exact elastica reference (`tests/reference_elastica.py`): energy balance; order under "
        "refinement; Euler's elastica at 1.2× and 3× the Euler load (16 → 64 cells)",
        lambda c: (
            f"{c.tol('elastica_energy_reissner', 'elastica_energy_deformed')} of work; "
            f"order in ({c.lo('elastica_grid_order_min')}, {c.tol('elastica_grid_order_max')}); "
            f"error < {c.tol('euler_elastica_12_error_64', 'euler_elastica_30_error_64')}, "
            f"order in ({c.lo('euler_elastica_12_order_min', 'euler_elastica_30_order_min')}, "
            f"{c.tol('euler_elastica_12_order_max', 'euler_elastica_30_order_max')})"
        ),
        lambda c: (
            f"{c.worst('elastica_energy_')}; {c.fixed('elastica_grid_order_min')}–"
            f"{c.fixed('elastica_grid_order_max')}; {c['euler_elastica_12_error_16']} → "
            f"{c['euler_elastica_12_error_64']} (1.2×), {c['euler_elastica_30_error_16']} → "
            f"{c['euler_elastica_30_error_64']} (3×)"
        ),
    ),
    (
        "exact kinematics option (`kinematics=sj.Exact()`, `tests/test_exact.py`): the numpy "
        "elastica on the same chain, 20 G to 1.58 rad (17 channels); energy balance; "
        "small-rotation limit vs the modal model (head displacement / deflection / base force); "
        "jacfwd (ForwardSensitivity) and grad vs central differences",
        lambda c: (
            f"{c.tol(*c.keys('exact_vs_numpy_'))} of peak; "
            f"{c.tol('exact_energy_balance')} of work; "
            f"{c.tol('exact_small_rotation_head_displacement')} / "
            f"{c.tol('exact_small_rotation_midspan_deflection')} / "
            f"{c.tol('exact_small_rotation_base_force')}; "
            "rel "
            f"{c.tol('exact_jacfwd_vs_central_difference', 'exact_grad_vs_central_difference')}"
        ),
        lambda c: (
            f"{c.span('exact_vs_numpy_')}; {c['exact_energy_balance']}; "
            f"{c['exact_small_rotation_head_displacement']} / "
            f"{c['exact_small_rotation_midspan_deflection']} / "
            f"{c['exact_small_rotation_base_force']}; "
            f"{c['exact_jacfwd_vs_central_difference']}, {c['exact_grad_vs_central_difference']}"
        ),
    ),
    (
        "rotary inertia: Rayleigh-beam frequencies, pinned (closed form, ω² = 0.3 and 1) and "
        "clamped (exact determinant)",
        lambda c: (
            f"rel {c.tol('rayleigh_pinned_rho3', 'rayleigh_pinned_rho10')} / "
            f"{c.tol('rayleigh_clamped')}"
        ),
        lambda c: f"{c.worst('rayleigh_pinned_')} / {c['rayleigh_clamped']}",
    ),
    (
        "Kelvin–Voigt modal frequencies and damping ζ = τω/2 (pinned, clamped); SLS dispersion "
        "relation; work = kinetic + stored + dissipated (20 G)",
        lambda c: (
            f"rel {c.tol(*c.keys('kv_'))}; rel {c.tol('sls_roots')}; "
            f"{c.tol('energy_balance_kelvin_voigt', 'energy_balance_sls')} of work"
        ),
        lambda c: (
            f"{c.worst('kv_')}; {c['sls_roots']}; "
            f"{c['energy_balance_kelvin_voigt']}, {c['energy_balance_sls']}"
        ),
    ),
    (
        "head–torso eccentricity: static beam-column with the end moment λ e a (independent "
        "`solve_bvp`, half the Euler load): deflection, moment over the column, moment at "
        "ξ = 0.95; energy balance along 20 G",
        lambda c: (
            f"{c.tol('eccentric_static_deflection')}, "
            f"{c.tol('eccentric_static_moment')}, {c.tol('eccentric_static_moment_095')}; "
            f"{c.tol('eccentric_energy_balance')} of work"
        ),
        lambda c: (
            f"{c['eccentric_static_deflection']}, {c['eccentric_static_moment']}, "
            f"{c['eccentric_static_moment_095']}; {c['eccentric_energy_balance']}"
        ),
    ),
    (
        "restraint: Winkler-beam frequencies (pinned, clamped); static beam-column on an "
        "elastic support (closed form, λ̄ = 1e3)",
        lambda c: f"rel {c.tol('winkler_pinned', 'winkler_clamped')}; {c.tol('restraint_static')}",
        lambda c: f"{c.worst('winkler_')}; {c['restraint_static']}",
    ),
    (
        "seat cushion: 2-DOF closed form (λ̄ = 1e3, massless-column limit) and the "
        "rigid-column 1-DOF limit (base force); order of convergence of the displacements "
        "to the rigid seat (half-sine); energy balance along a solve",
        lambda c: (
            f"{c.tol('cushion_two_dof')} (1/λ̄); "
            f"{c.tol('cushion_rigid_column_base_force')}; in "
            f"({c.lo('cushion_order_min')}, {c.tol('cushion_order_max')}); "
            f"{c.tol('cushion_energy_balance')} of work"
        ),
        lambda c: (
            f"{c['cushion_two_dof']}; {c['cushion_rigid_column_base_force']}; "
            f"{c.fixed('cushion_order_min')}–{c.fixed('cushion_order_max')}; "
            f"{c['cushion_energy_balance']}"
        ),
    ),
]

EXACT: list[Row] = [
    (
        "the numpy elastica on the same 32-segment chain, paper's 20 G case, 40 ms (to 1.58 "
        "rad, 8 % strain): 17 channels",
        lambda c: f"{c.tol(*c.keys('exact_vs_numpy_'))} of peak",
        lambda c: c.span("exact_vs_numpy_"),
    ),
    (
        "where the column's maximum stress is, same case",
        lambda c: f"{c.tol('exact_max_stress_location')} of L",
        lambda c: f"{c['exact_max_stress_location']} of L",
    ),
    _one("energy: kinetic + strain − base work", "exact_energy_balance", "{} of the work"),
    (
        "small-rotation limit against the modal model (bow 0.1 in, 2 G, 40 ms, 32 segments): "
        "head displacement, mid-span deflection, base force",
        lambda c: (
            f"{c.tol('exact_small_rotation_head_displacement')}, "
            f"{c.tol('exact_small_rotation_midspan_deflection')}, "
            f"{c.tol('exact_small_rotation_base_force')} of peak"
        ),
        lambda c: (
            f"{c['exact_small_rotation_head_displacement']}, "
            f"{c['exact_small_rotation_midspan_deflection']}, "
            f"{c['exact_small_rotation_base_force']} (the chain's dispersion of the onset front)"
        ),
    ),
    (
        "forward sensitivities (`ForwardSensitivity`, jacfwd) and reverse mode (`jax.grad`) "
        "against central differences, in Y0, λ̄, E",
        lambda c: (
            f"rel {c.tol('exact_jacfwd_vs_central_difference', 'exact_grad_vs_central_difference')}"
        ),
        lambda c: (
            f"{c['exact_jacfwd_vs_central_difference']}, {c['exact_grad_vs_central_difference']}"
        ),
    ),
    (
        "batch (E, Y0 per sample) against single solves; new property values do not recompile",
        lambda c: f"{c.tol('exact_batch_vs_single')} of peak; 0 compiles",
        lambda c: f"{c['exact_batch_vs_single']} of peak; 0 compiles",
    ),
]


def _fit_row(c: Checks, name: str, scale: float, unit: str) -> str:
    est, lo, hi, truth = (
        c.value(f"law_fit_{name}_{w}") / scale for w in ("estimate", "low", "high", "truth")
    )
    return f"{est:.3g}{unit}, Wald ({lo:.3g}, {hi:.3g}), truth {truth:.3g}"


COMPONENTS: list[Row] = [
    (
        "at β = 0 it is the paper's column (the quadrature is exact for the modes): base and "
        "head force, deflection, max stress, strain energy",
        lambda c: f"{c.tol(*c.keys('law_beta0_'))} of peak",
        lambda c: c.worst("law_beta0_"),
    ),
    (
        "against an independent finite-difference solution with the same law "
        "([tests/reference_fd_law.py](../tests/reference_fd_law.py), 256 cells), 16 G "
        "half-sine of 20 ms, β = 3: base force at 8/4, 16/8, 32/16 modes; head force and "
        "mid-span offset at 32/16",
        lambda c: (
            "falls with the modes, "
            f"< {c.tol('law_vs_fd_base_force_32_16')} at 32/16; "
            f"{c.tol('law_vs_fd_head_force_32_16')}, {c.tol('law_vs_fd_midspan_offset_32_16')}"
        ),
        lambda c: (
            f"{c['law_vs_fd_base_force_8_4']}, {c['law_vs_fd_base_force_16_8']}, "
            f"{c['law_vs_fd_base_force_32_16']} of peak; {c['law_vs_fd_head_force_32_16']}, "
            f"{c['law_vs_fd_midspan_offset_32_16']}"
        ),
    ),
    (
        "the law matters there: the elastic column against the same FD solution (base force)",
        lambda c: f"> {c.lo('law_vs_fd_elastic_base_force')} of peak",
        lambda c: f"{c['law_vs_fd_elastic_base_force']} of peak",
    ),
    _one(
        "energy: base work = kinetic + stored, no dissipation",
        "law_energy_balance",
        "{} of the work",
    ),
    (
        "a new β compiles nothing (asserted); d(peak force)/dβ through the solve against "
        "central differences",
        lambda c: f"same program; rel {c.tol('law_grad_beta')}",
        lambda c: f"same program; {c['law_grad_beta']}",
    ),
    (
        "E and β fitted to two FD drop tests (8 and 16 G, base force with 2 % noise): the truth "
        "inside both 95 % Wald intervals, both identifiable",
        lambda c: "truth inside",
        lambda c: f"E {_fit_row(c, 'E', 1e6, ' MPa')}; β {_fit_row(c, 'material.beta', 1.0, '')}",
    ),
]


def components() -> str:
    return _table(COMPONENTS)


def _early(c: Checks) -> str:
    rows = [
        "| channel | Kelvin–Voigt, τ = 2 ms | SLS, τ = 15 ms, E∞/E = 0.5 | bound (KV / SLS) |",
        "| --- | --- | --- | --- |",
    ]
    for ch, label in (
        ("axial_shortening", "axial shortening"),
        ("base_force", "base force"),
        ("max_stress", "max fibre stress"),
    ):
        kv, sls = f"early_response_kv_{ch}", f"early_response_sls_{ch}"
        rows.append(f"| {label} | {c[kv]} | {c[sls]} | {c.tol(kv)} / {c.tol(sls)} |")
    return "\n".join([*rows, "", c.footer()])


def _table(rows: list[Row]) -> str:
    c = Checks(json.loads((ROOT / SOURCE).read_text()))
    out = ["| check | tolerance | measured |", "| --- | --- | --- |"]
    out += [f"| {check} | {tol(c)} | {value(c)} |" for check, tol, value in rows]
    return "\n".join([*out, "", c.footer()])


def verification() -> str:
    return _table(MODEL)


def exact_checks() -> str:
    return _table(EXACT)


def early_response() -> str:
    return _early(Checks(json.loads((ROOT / SOURCE).read_text())))
