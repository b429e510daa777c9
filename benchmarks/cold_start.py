"""Cold and warm starts of the command line, this tree beside a baseline commit.

    python benchmarks/cold_start.py [--baseline f304eb6] [--warm 2] [--only simulate,fit,mc]

For each command (``spinejax simulate``; ``spinejax fit fit/synthetic_drop.toml``; ``spinejax
mc uq/paper_20g.toml --n 256``) and each code (the baseline, checked out into a temporary
folder and run through this venv with PYTHONPATH pointing at it, then this tree), one after
the other: a cold run from an empty cache folder (SPINEJAX_CACHE_DIR: JAX's compiled
programs and spinejax's traced ones), then ``--warm`` warm runs on that folder (the best is
kept). Each run is the console script in a fresh process, as a user runs it. Prints wall
seconds, the CPU seconds of the process, and cold / warm, and writes
results/cold_start.json. Only the ratios, and times from one run of this script, compare:
the VM's speed drifts.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

COMMANDS = {
    "simulate": lambda root: ["simulate"],
    "fit": lambda root: ["fit", str(root / "fit" / "synthetic_drop.toml")],
    "mc": lambda root: ["mc", str(root / "uq" / "paper_20g.toml"), "--n", "256", "--quiet"],
}


def run(root: Path, args: list[str], cache: Path, out: Path) -> tuple[float, float]:
    """One console-script run of ``args`` with this venv and ``root``'s code: (wall, CPU)."""
    env = dict(os.environ, SPINEJAX_CACHE_DIR=str(cache), PYTHONPATH=str(root))
    env.pop("SPINEJAX_NO_CACHE", None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "spinejax_cli", *args, "--out", str(out)],
        env=env,
        cwd=out.parent,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode not in (0, 3):  # 3: a fit that did not converge still ran
        raise RuntimeError(f"{args} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--baseline", default="f304eb6", help="commit to compare with ('' for none)")
    ap.add_argument("--warm", type=int, default=2, help="warm runs after each cold one")
    ap.add_argument("--only", default=",".join(COMMANDS), help="commands, comma-separated")
    ap.add_argument("--out", default=str(HERE / "results"))
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="spinejax-cold-") as tmp:
        codes = {}
        if a.baseline:
            base = Path(tmp) / "baseline"
            base.mkdir()
            archive = subprocess.run(
                ["git", "-C", str(ROOT), "archive", a.baseline], check=True, capture_output=True
            ).stdout
            subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
            codes[a.baseline] = base
        head = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
        ).stdout.strip()
        codes[f"{head} (this tree)"] = ROOT
        for name in a.only.split(","):
            for label, root in codes.items():
                work = Path(tempfile.mkdtemp(dir=tmp))
                cache = work / "cache"
                cold = run(root, COMMANDS[name](root), cache, work / "cold")
                warm = min(
                    (
                        run(root, COMMANDS[name](root), cache, work / f"warm{i}")
                        for i in range(a.warm)
                    ),
                    key=lambda r: r[0],
                )
                row = dict(
                    command=name,
                    code=label,
                    cold_s=round(cold[0], 1),
                    cold_cpu_s=round(cold[1], 1),
                    warm_s=round(warm[0], 1),
                    warm_cpu_s=round(warm[1], 1),
                    ratio=round(cold[0] / warm[0], 2),
                )
                rows.append(row)
                cold_s, cold_cpu = row["cold_s"], row["cold_cpu_s"]
                print(
                    f"{name:<9} {label:<22} cold {cold_s:6.1f} s (cpu {cold_cpu:6.1f})"
                    f"  warm {row['warm_s']:6.1f} s (cpu {row['warm_cpu_s']:6.1f})"
                    f"  cold/warm {row['ratio']:.2f}",
                    flush=True,
                )
    # the machine and commit beside the rows, for docs/tables.py (bench's helpers import
    # JAX, which this script otherwise leaves to the commands it times)
    sys.path.insert(0, str(Path(__file__).parent))
    from bench import commit, machine

    doc = dict(machine=machine(), commit=commit(), rows=rows)
    Path(a.out).mkdir(parents=True, exist_ok=True)
    (Path(a.out) / "cold_start.json").write_text(json.dumps(doc, indent=1))


if __name__ == "__main__":
    main()
