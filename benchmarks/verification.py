"""Record what the verification tests measured, for the docs' verification tables:

    python benchmarks/verification.py [PYTEST_ARGS ...]

Runs the tests that take the ``measured`` fixture (tests/conftest.py: each states a check's
measured value and its tolerance there) with SPINEJAX_RECORD_MEASURED set, both tiers, and,
if every one of them passes, writes ``benchmarks/results/verification.json``: each key's
value, bounds (``tol``, ``lo``) and test, with the machine and the commit. ``python
docs/tables.py`` then writes the tables of docs/model.md, docs/refinements.md and
docs/components.md from it. Extra arguments go to
pytest (``-k exact`` records the exact kinematics' checks again): keys recorded by this run
replace those stored, the others are kept with the commit that recorded them; a run without
arguments writes the record anew (a check whose test is gone leaves it). Takes about
5 minutes on two cores (the FD comparisons and the exact chain's solves are in it).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench import commit, machine, script_parser  # noqa: E402


def main() -> int:
    ap = script_parser(__doc__ or "")
    args, pytest_args = ap.parse_known_args()
    out = Path(args.out) / "verification.json"
    with tempfile.TemporaryDirectory(prefix="spinejax-measured-") as folder:
        env = dict(os.environ, SPINEJAX_RECORD_MEASURED=folder)
        cmd = [sys.executable, "-m", "pytest", "-q", "-m", "", *pytest_args]
        rc = subprocess.run(cmd, cwd=HERE.parent, env=env).returncode
        if rc != 0:
            print(f"pytest exited with {rc}: nothing written", file=sys.stderr)
            return rc
        lines = [
            json.loads(line)
            for path in sorted(Path(folder).glob("*.jsonl"))
            for line in path.read_text().splitlines()
            if line.strip()
        ]
    if not lines:
        print("no test recorded a value: nothing written", file=sys.stderr)
        return 1
    # a key recorded twice in one run: two tests, parameters or loop passes share a name
    twice = [k for k, n in Counter(r["key"] for r in lines).items() if n > 1]
    if twice:
        print(f"keys recorded more than once: {twice}: nothing written", file=sys.stderr)
        return 1
    doc = json.loads(out.read_text()) if out.exists() and pytest_args else {"checks": {}}
    here, rev = machine(), commit()
    for r in lines:
        doc["checks"][r["key"]] = dict(
            value=r["value"], tol=r["tol"], lo=r["lo"], test=r["test"], commit=rev, machine=here
        )
    doc["checks"] = dict(sorted(doc["checks"].items()))
    out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {out}: {len(lines)} values from this run, {len(doc['checks'])} in all")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
