"""pfem_skfem: explicit and implicit PFEM for 2D orthogonal metal cutting.

Units everywhere inside the package (DESIGN.md §2): mm, s, N, MPa, K, t/mm³, mJ.
See ``docs/ARCHITECTURE.md`` for the array conventions shared by all modules.
"""

__version__ = "0.1.0"
