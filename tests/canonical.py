"""The suite's canonical solve configuration, shared by the test files.

A solve's program is fixed by its static settings: the mode counts, supports, material and
seat models, solver, step limit, the number of save times, the pulse's kind and whether
the span-wise fields are returned; the properties, the pulse's values, the tolerances, the
duration and the save times themselves are traced, and new values reuse the program. Tests
that solve with these settings share one traced and compiled program per process (and, the
compiled part, per run: the processes share one compilation cache, tests/conftest.py), where
each file's own near-identical settings compiled one each.

``TINY``: the paper's column over 10 ms (the axial wave from the 20 G onset has not reached
the head yet, at 12.9 ms), 8 axial / 6 bending modes, 11 saved times, rtol 1e-10: 30 Dopri8
steps, ~0.1 s a solve under the suite's compile flags. Replace ``duration`` (20 ms takes the
wave past the head: the reflections and the bending response develop) or ``rtol`` and
``atol`` (1e-12: a solve smooth in the properties to ~1e-12, for central differences) and
the program is the same; change anything else and it is another.
"""

import spinejax as sj

TINY = sj.SolveOptions(duration="10 ms", n_save=11, n_axial=8, n_bending=6, rtol=1e-10, atol=1e-12)
