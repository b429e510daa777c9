"""``spinejax simulate``: one run of the model, written as CSV, JSON and a figure."""

from __future__ import annotations

import sys

import numpy as np

from .._inputs.forcing import covering_duration
from .._report import FORMATS, run_simulation
from .common import (
    EXIT_STATUS,
    PRESETS,
    add_command,
    add_out,
    add_solve_options,
    add_switches,
    add_units,
    build_properties,
    build_pulse,
    check_pulse_against,
    command_line,
    parse_set,
    positive_float,
    read_properties_file,
    save_count,
    solve_options,
)

NAME = "simulate"
#: The saved times' interval [ms] by default: the paper's 40 ms in 400 steps.
SAVE_EVERY_MS = 0.1
SOLVE_FLAGS = (
    "duration",
    "supports",
    "n_axial",
    "n_bending",
    "rtol",
    "accuracy",
    "material",
    "seat",
    "restraint",
    "kinematics",
    "n_segments",
)

EPILOG = (
    """\
properties (--set NAME=VALUE and --properties FILE.toml; VALUE needs a unit):
  E        Young's modulus               e.g. E=7428psi, E=51.2MPa
  A        cross-sectional area          e.g. A=1.8in**2, A=11.6cm**2
  r        radius of gyration (I = A r^2) e.g. r=0.527in
  L        effective spinal length       e.g. L=18in
  Y0       eccentricity of the curve     e.g. Y0=1.5in (Y0=0in: a straight column)
  M        head + upper-torso mass       e.g. M=0.055lbf*s**2/in, M=9.6kg
  lam_bar  mass ratio M/(mu A L)         e.g. lam_bar=0.33 (or give mu, a density)
  d        extreme-fibre distance        e.g. d=0.9in (default sqrt(3) r; not in the paper)
  zeta_axial, zeta_bending  modal damping ratios (default 0)
  rotary_inertia  rotary-inertia factor omega^2 (default 0; 1: the section's own)
  kv_tau   Kelvin-Voigt retardation time e.g. kv_tau=2ms (with --material kelvin_voigt)
  sls_tau, sls_ratio  standard linear solid e.g. sls_tau=15ms sls_ratio=0.5 (--material sls)
  head_offset  head-torso mass centre's offset from the column's top, + on the bow's
           (posterior) side, e.g. head_offset=-3cm (3 cm forward); default 0, pinned ends only
  head_inertia  its moment of inertia about its centre e.g. head_inertia=0.14kg*m**2
  restraint_stiffness, restraint_damping  lateral restraint per metre of column (default 0)
                            e.g. restraint_stiffness=20kN/m**2 restraint_damping=300N*s/m**2
  cushion_stiffness, cushion_damping, base_mass  seat cushion (with --seat cushion: the
                            pulse is the seat pan's; stiffness and mass must be > 0)
                            e.g. cushion_stiffness=300kN/m cushion_damping=2kN*s/m base_mass=10kg
  cushion_stroke  the cushion's usable stroke (default 50 mm): the model's cushion is
                            linear and never bottoms out, so a run is outside the model
                            from the first time the cushion compresses past it
  A properties file holds NAME = "VALUE UNIT" lines; every dimensional value needs its
  unit (a bare number is refused), lam_bar and zeta_* are bare numbers:
      E = "7428 psi"
      Y0 = "1.5 in"
      lam_bar = 0.33
  The preset is applied first, then the file, then each --set.

pulses (--pulse; the peak is --gz G, default 20, for the analytic shapes):
  constant                    suddenly applied and held (the paper's case)
  half-sine:MS                a half sine lasting MS milliseconds
  trapezoid:RISE,PLATEAU,FALL ramps and plateau in milliseconds
  FILE.csv                    a measured pulse: columns t_ms (or t_s) and a_G (or a_m_s2),
                              run at its own amplitude; with --gz, scaled so that its peak
                              is --gz G. The acceleration is zero after the table's end
                              (and before its start). summary.json "pulse" records the
                              source, the peak it ran at and whether it was scaled.
  Without --duration-ms a run lasts 40 ms or until its pulse ends, when that is later; a
  duration given is kept, and the table says when the run stops before its pulse does.

output (--out DIR, written complete or not at all):
  timeseries.csv   every channel with its unit in the column name (base_accel_g: a(t)),
                   valid (0/1: in the theory: within the validity limits at this and
                   every earlier time; 0 from the first time past a limit on, the one
                   definition the summary's peaks, the figure's shading, Monte Carlo and
                   the fits use) and within_limits (0/1: within the limits at this time
                   alone; not validity: a state can come back within them, its history
                   cannot). Limits: slope |y'| <= 0.5 rad (exact kinematics: the
                   tangent's angle |theta| <= pi/2, past which the column folds back
                   towards the seat), axial strain <= 10 %, a cushion within its stroke
  summary.json     headline: the largest compressive fibre stress over the column; peaks
                   with their times and locations (x from the base), each reached outside
                   the theory marked ("outside_theory") with the in-theory peak beside it,
                   each at the last saved time of its window and still rising there marked
                   "still_rising" (a bound, not the peak; the table writes >= or <=); the
                   model (material, seat, restraint, kinematics), the pulse and whether the
                   run covers it ("window"), bending share, validity flags, the DRI (of the
                   seat pan's pulse), settings (the command line as given)
  response.png     a span x time map of the fibre stress with the critical section, a(t),
                   deflection, forces, mid-span stresses and slope with its validity limit
                   (not with --no-figures)
  timeseries.mat   (--format mat) the same columns and the summary's numbers, for MATLAB
  A force minimum is reported as tension only when it is below the modal truncation
  residual (the force at t = 0, exactly 0 in the theory); otherwise "no tension".

examples:
  spinejax simulate                                  # the paper: 20 G, 40 ms, pinned
  spinejax simulate --gz 10 --units si --out run10
  spinejax simulate --set E=7428psi --set Y0=1.5in --supports clamped
  spinejax simulate --pulse half-sine:100 --gz 15 --duration-ms 120   # past the pulse
  spinejax simulate --pulse seat.csv --properties subject.toml   # as measured
  spinejax simulate --pulse seat.csv --gz 18                      # scaled to 18 G
  spinejax simulate --format mat                                  # also timeseries.mat
  spinejax simulate --kinematics exact     # finite rotations, up to a quarter turn (pi/2)

"""
    + EXIT_STATUS
)


def add_parser(sub) -> None:
    sim = add_command(
        sub,
        NAME,
        "solve one run and write timeseries.csv, summary.json and response.png",
        (
            "Solve the curved column under a base acceleration pulse and write the time\n"
            "series, a JSON summary and a figure, and print a table of the peaks.\n"
            "With no options: the paper's properties, a constant 20 G pulse, 40 ms, pinned ends."
        ),
        EPILOG,
    )
    sim.add_argument(
        "--preset",
        choices=PRESETS,
        default="paper-1970",
        help="starting property set (default: %(default)s, the paper's table)",
    )
    sim.add_argument(
        "--gz",
        type=positive_float("a positive acceleration in G"),
        default=None,
        metavar="G",
        help="peak in G; default 20 for constant/half-sine/trapezoid; a CSV pulse runs at "
        "its own amplitude unless --gz is given",
    )
    sim.add_argument(
        "--pulse",
        default="constant",
        metavar="constant|half-sine:MS|trapezoid:RISE,PLATEAU,FALL|FILE.csv",
        help="pulse shape (default: constant); see 'pulses' below",
    )
    add_solve_options(
        sim,
        SOLVE_FLAGS,
        chosen_later={"duration": "40, or the pulse's end when later, so the run covers it"},
    )
    sim.add_argument(
        "--save-every-ms",
        type=positive_float("a positive time in ms"),
        default=SAVE_EVERY_MS,
        metavar="T",
        help="interval of the saved times in milliseconds (default: %(default)g; the same "
        "pulse then gives the same saved times and peaks whatever the duration)",
    )
    sim.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        dest="set",
        help="override one property, with its unit (repeatable), e.g. "
        "--set E=7428psi --set Y0=1.5in",
    )
    sim.add_argument(
        "--properties",
        metavar="FILE.toml",
        help='TOML file of NAME = "VALUE UNIT" overrides (applied before --set)',
    )
    add_units(sim, help="units of the output files and table (default: %(default)s, as the paper)")
    sim.add_argument(
        "--format",
        action="append",
        choices=FORMATS,
        default=[],
        dest="formats",
        help="also write this format (repeatable): mat writes timeseries.mat for MATLAB; "
        "csv and json (timeseries.csv, summary.json) are always written",
    )
    add_switches(sim, {"--no-figures": "write timeseries.csv and summary.json only (no figure)"})
    add_out(sim, "spinejax-out")


def run(args) -> int:
    set_values = parse_set(args.set)
    file_values = read_properties_file(args.properties) if args.properties else {}
    props = build_properties(args.preset, file_values, set_values)
    options = solve_options(args, SOLVE_FLAGS)
    pulse = build_pulse(args.pulse, args.gz)
    if args.duration is None:  # not given: the run covers its pulse
        options = options.replace(duration=np.float64(covering_duration(pulse, options.duration)))
    options = options.replace(n_save=save_count(options.duration, args.save_every_ms * 1e-3))
    check_pulse_against(pulse, options.t_end)
    settings = {
        "preset": args.preset,
        "properties_file": args.properties,
        "overrides_file": dict(file_values),
        "overrides_set": dict(set_values),
        "command": command_line(args),
        "gz_requested": args.gz,
    }
    run_simulation(
        props,
        pulse,
        options=options,
        out_dir=args.out,
        units=args.units,
        settings=settings,
        echo=sys.stdout,
        formats=[f for f in args.formats if f == "mat"],
        figures=not args.no_figures,
        status=sys.stderr if sys.stderr.isatty() else None,
    )
    return 0
