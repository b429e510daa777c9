"""A seat cushion of one's own, written outside spinejax as a user would: a foam that
stiffens as it compresses (docs/components.md, *A seat of your own*).

    F_c = k d (1 + (d / d_lock)^2) + c d_t,    d = U_s - U_b (compression > 0)

with k, c the properties ``cushion_stiffness``, ``cushion_damping`` (as the linear
``Cushion``, which ``prepare`` reads) and ``d_lock`` the compression at which the foam is
twice as stiff, in units of r (the column's radius of gyration: the seat's laws are written
non-dimensionally, length r, force A E). d_lock -> infinity is the linear cushion.

    import spinejax as sj
    from stiffening_foam import StiffeningFoam

    props = sj.Properties.paper_1970(cushion_stiffness="80 kN/m", base_mass="10 kg")
    r = sj.simulate(props, sj.half_sine(15, "30 ms"), seat=StiffeningFoam(d_lock=1.0))
"""

import spinejax as sj


class StiffeningFoam(sj.Cushion):
    """F_c = k d (1 + (d / d_lock)^2) + c d_t; stored energy k (d^2 / 2 + d^4 / (4 d_lock^2));
    the damper's power c d_t^2 is the linear cushion's. ``d_lock``: per r, dimensionless."""

    d_lock: float = 1.0

    def force(self, d, v):
        return self.k * d * (1 + (d / self.d_lock) ** 2) + self.c * v

    def stored_energy(self, d):
        return self.k * (d**2 / 2 + d**4 / (4 * self.d_lock**2))
