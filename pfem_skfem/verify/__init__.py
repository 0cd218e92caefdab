"""Solution verification: how far a scene's outputs are from their mesh-converged values.

* :mod:`.richardson` — Richardson extrapolation, the observed order and the GCI of a sequence
  of levels (Celik et al. 2008), the least-squares fit of four or more (Eça & Hoekstra 2014).
"""

from .richardson import SAFETY_FACTOR, Richardson, least_squares, observed_order, richardson

__all__ = ["least_squares", "observed_order", "Richardson", "richardson", "SAFETY_FACTOR"]
