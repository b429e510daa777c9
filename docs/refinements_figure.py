"""docs/refinements_20g.png: the refinements of docs/refinements.md on the paper's 20 G case.

Run from the repository root: ``python docs/refinements_figure.py`` (a few minutes on two
cores: five compiled programs, elastic / Kelvin-Voigt / SLS / seat cushion / exact
kinematics; the eccentric-head and restraint cases reuse the elastic one). Prints the
numbers the page quotes and writes them, with the machine and commit, to
``benchmarks/results/refinements.json``, from which ``python docs/tables.py`` writes the
page's table. Every curve: the paper's constants, constant 20 G from t = 0, pinned ends, 32
axial and 32 bending modes (the exact kinematics: 128 segments), rtol 1e-8, ``n_tail=0`` for
all (the closed-form tail is the elastic rod's and is off for the viscoelastic models and the
cushion, so off for the elastic reference too).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import spinejax as sj  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "benchmarks"))
from bench import machine, write_results  # noqa: E402

IN, LBF, PSI = 0.0254, 4.4482216152605, 6894.757293168361

#: (label, the table's label, solve options, property changes, line style; None: printed,
#: not drawn): the plausible values of docs/refinements.md
CASES = [
    ("elastic (paper)", "elastic (the paper's model)", {}, {}, "k-"),
    ("rotary inertia, omega^2 = 1", "rotary inertia, ω² = 1", {}, dict(rotary_inertia=1.0), "C0--"),
    (
        "Kelvin-Voigt, tau = 2 ms",
        "Kelvin–Voigt, τ = 2 ms",
        dict(material="kelvin_voigt"),
        dict(kv_tau="2 ms"),
        "C1-",
    ),
    (
        "SLS, tau = 15 ms, E_inf/E = 0.5",
        "SLS, τ = 15 ms, E∞/E = 0.5",
        dict(material="sls"),
        dict(sls_tau="15 ms", sls_ratio=0.5),
        "C3-.",
    ),
    # the head-torso mass centre 3 cm forward of the spine (the concave side: e < 0), alone
    # and with the mass's own moment of inertia J
    (
        "head 3 cm forward, e = -3 cm",
        "head 3 cm forward, e = −3 cm",
        {},
        dict(head_offset="-3 cm"),
        "C2-",
    ),
    (
        "head 3 cm forward, e = -3 cm, J = 0.14 kg m^2",
        "head 3 cm forward, e = −3 cm, J = 0.14 kg m²",
        {},
        dict(head_offset="-3 cm", head_inertia="0.14 kg*m**2"),
        "C2:",
    ),
    # the sign of e (the mass behind the spine) and J alone
    ("head 3 cm back, e = +3 cm", "head 3 cm back, e = +3 cm", {}, dict(head_offset="3 cm"), None),
    (
        "J = 0.14 kg m^2 alone (e = 0)",
        "J = 0.14 kg m² alone (e = 0)",
        {},
        dict(head_inertia="0.14 kg*m**2"),
        None,
    ),
    (
        "cushion, 300 kN/m, 2 kN s/m, m_p 10 kg",
        "seat cushion, 300 kN/m, 2 kN s/m, m_p = 10 kg",
        dict(seat="cushion"),
        dict(cushion_stiffness="300 kN/m", cushion_damping="2 kN*s/m", base_mass="10 kg"),
        "C5-",
    ),
    (
        "restraint, 20 kN/m^2, 300 N s/m^2",
        "restraint, 20 kN/m², 300 N s/m²",
        {},
        dict(restraint_stiffness="20 kN/m**2", restraint_damping="300 N*s/m**2"),
        "C4:",
    ),
    (
        "exact kinematics (elastica, 128 segments)",
        "exact kinematics (elastica, 128 segments)",
        dict(kinematics="exact"),
        {},
        "C6-",
    ),
]


def main() -> None:
    paper = sj.Properties.paper_1970()
    opts = sj.SolveOptions(n_tail=0, n_save=401)
    fig, axes = plt.subplots(3, 1, figsize=(7.0, 9.0), sharex=True)
    rows = []
    for label, table_label, options, changes, style in CASES:
        r = sj.simulate(paper.replace(**changes), sj.constant(20), options=opts, **options)
        t = np.asarray(r.t)
        i10 = int(np.argmin(np.abs(t - 0.010)))
        print(
            f"{label:46s} deflection 40 ms {float(r.midspan_deflection[-1]) / IN:7.3f} in | "
            f"peak base / seat force {float(np.max(r.base_force)) / LBF:7.1f} / "
            f"{float(np.max(r.seat_force)) / LBF:7.1f} lbf | max_stress 10 / 40 ms "
            f"{float(r.max_stress[i10]) / PSI:7.1f} / {float(r.max_stress[-1]) / PSI:7.1f} psi "
            f"(x = {float(r.max_stress_x[-1]) / IN:4.1f} in), peak "
            f"{float(np.max(r.max_stress)) / PSI:7.1f} psi | dissipated / work 40 ms "
            f"{float(r.dissipated_energy[-1] / r.base_work[-1]):.3f} | peak cushion "
            f"compression {float(np.max(r.cushion_compression)) * 1e3:5.1f} mm | steps "
            f"{int(r.num_steps)}"
        )
        # the table gives no dissipated / work where a damper outside the column (the
        # cushion's, the restraint's) dissipates: null
        outside = "seat" in options or "restraint_damping" in changes
        rows.append(
            dict(
                case=table_label,
                label=label,
                drawn=style is not None,
                deflection_40ms_in=float(r.midspan_deflection[-1]) / IN,
                peak_base_force_lbf=float(np.max(r.base_force)) / LBF,
                peak_seat_force_lbf=float(np.max(r.seat_force)) / LBF,
                max_stress_10ms_psi=float(r.max_stress[i10]) / PSI,
                max_stress_40ms_psi=float(r.max_stress[-1]) / PSI,
                max_stress_x_40ms_in=float(r.max_stress_x[-1]) / IN,
                peak_max_stress_psi=float(np.max(r.max_stress)) / PSI,
                dissipated_over_work_40ms=None
                if outside
                else float(r.dissipated_energy[-1] / r.base_work[-1]),
                peak_cushion_compression_mm=float(np.max(r.cushion_compression)) * 1e3,
                steps=int(r.num_steps),
            )
        )
        if style is None:
            continue
        axes[0].plot(t * 1e3, np.asarray(r.midspan_deflection) / IN, style, label=label)
        axes[1].plot(t * 1e3, np.asarray(r.base_force) / LBF, style, label=label)
        axes[2].plot(t * 1e3, np.asarray(r.max_stress) / PSI, style, label=label)
    axes[0].set_ylabel("mid-span deflection y - y0 [in]")
    axes[1].set_ylabel("base force P(0) [lbf]")
    axes[2].set_ylabel("max compressive fibre stress\nover the column [psi]")
    axes[2].set_xlabel("t [ms]")
    axes[0].set_title(
        "Refinements on the paper's 20 G case\n(pinned; 32/32 modes, exact: 128 segments)"
    )
    axes[0].legend(fontsize=7)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(HERE / "refinements_20g.png", dpi=120)
    print(f"wrote {HERE / 'refinements_20g.png'}")
    settings = dict(
        n_axial=opts.n_axial,
        n_bending=opts.n_bending,
        n_segments=opts.n_segments,
        rtol=opts.rtol,
        n_tail=opts.n_tail,
        n_save=opts.n_save,
    )
    write_results(
        HERE.parent / "benchmarks" / "results",
        "refinements.json",
        dict(
            machine=machine(),
            case="the paper's 20 G, constant from t = 0, pinned ends, 0-40 ms",
            settings=settings,
            rows=rows,
        ),
    )


if __name__ == "__main__":
    main()
