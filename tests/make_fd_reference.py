"""Write the stored finite-difference reference solutions (tests/data/paper_fd_*.npz).

The paper's 20 G case on 256 cells with the axial remainder 4x refined is the reference the
modal model is checked against (test_against_fd) and the finest level of the FD solver's
own grid-convergence check (test_reference_fd). Each solve takes ~2-3 min of one core, so
the suite reads them from here; every file records a hash of the FD solver's source and of
its arguments, and the tests refuse a file whose hash no longer matches (``helpers.paper_fd``):
after a change to tests/reference_fd.py or tests/exact_rod.py, run

    python tests/make_fd_reference.py [pinned|clamped] [r4|r1|unsplit] [64|128|256]
    python tests/make_fd_reference.py stress [pinned|clamped]   (test_stress's, with fields)

and commit the new files.
"""

import sys
import time

import numpy as np
from helpers import STORED_FD, fd_source_hash, paper_fd_compute, stored_fd_path, write_stress_fd


def main(argv: list[str]) -> None:
    if argv[:1] == ["stress"]:  # test_stress's fields (helpers.stress_fd)
        for supports in argv[1:] or ["pinned", "clamped"]:
            t = time.time()
            print(f"{write_stress_fd(supports)}: {time.time() - t:.0f} s")
        return
    for case in STORED_FD:
        tags = {case[0], "unsplit" if not case[3] else f"r{case[2]}", str(case[1])}
        if not set(argv) <= tags:  # every word given must name this case
            continue
        t = time.time()
        r = paper_fd_compute(*case)
        arrays = {k: np.asarray(v) for k, v in r.items() if np.ndim(v) == 1 and k != "x"}
        path = stored_fd_path(*case)
        np.savez_compressed(path, source_hash=fd_source_hash(*case), **arrays)
        print(f"{path}: {time.time() - t:.0f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
