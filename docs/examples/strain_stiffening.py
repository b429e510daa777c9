"""A disc law of one's own, written outside spinejax as a user would: the strain-stiffening
column of docs/components.md, sigma = E eps (1 - beta eps).

The axial strain eps = w' + (y'^2 - y0'^2) / 2 is negative in compression, so beta > 0
stiffens the column as it is compressed (the discs' toe region, read the other way: soft at
first, stiffer under load) and softens it in tension. beta = 0 is the paper's column.

    import spinejax as sj
    from strain_stiffening import StrainStiffening

    options = sj.SolveOptions(material=StrainStiffening(beta=3.0))
    r = sj.simulate(sj.Properties.paper_1970(), sj.half_sine(16, "20 ms"), options=options)

A fit frees ``beta`` by its path, ``sj.FreeParameter("material.beta", 1.0)``.
"""

import spinejax as sj


class StrainStiffening(sj.ElasticLaw):
    """sigma = E eps (1 - beta eps): the stored energy per unit length E A (eps^2 / 2 -
    beta eps^3 / 3), non-dimensional (unit A E). ``beta``: dimensionless."""

    beta: float = 0.0

    def energy(self, eps):
        return eps**2 / 2 - self.beta * eps**3 / 3
