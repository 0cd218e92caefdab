"""Solution verification: how far a scene's outputs are from their mesh-converged values.

* :mod:`.richardson` — Richardson extrapolation, the observed order and the GCI of a sequence
  of levels (Celik et al. 2008), the least-squares fit of four or more (Eça & Hoekstra 2014);
* :mod:`.analysis` — the error bar of one output: which procedure for which convergence, the
  safety factor against the formal order, the step check, the stopping rule, the recommendation;
* :mod:`.levels` — the mesh levels of a scene: h_min and the initial spacings scaled by R^k;
* :mod:`pfem_skfem.verify.study` — a verification on disk, as a study of its levels (one case folder each);
* :mod:`.procedure` — ``pfem-skfem verify``: levels coarsest first until the bars are small enough;
* :mod:`.report` — ``verify.md``, ``verify.csv``, ``verify.json``.

It sits above :mod:`pfem_skfem.cutting` (it runs scenes through its study runner and reads its
run model); only the command line imports it back.
"""

from .richardson import SAFETY_FACTOR, Richardson, least_squares, observed_order, richardson
from .analysis import NEAR_ORDER, OUTPUTS, Output, OutputResult, all_below, analyse, recommend
from .levels import Level, level_ks, level_scene, plan_levels
from .study import level_row, open_verification, study_text
from .procedure import DEFAULT_LEVELS, VerifyError, verify
from .report import dumps, markdown, write_report

__all__ = ["all_below", "analyse", "DEFAULT_LEVELS", "dumps", "least_squares", "Level", "level_ks",
           "level_row", "level_scene", "markdown", "NEAR_ORDER", "observed_order",
           "open_verification", "Output", "OUTPUTS", "OutputResult", "plan_levels", "recommend",
           "Richardson", "richardson", "SAFETY_FACTOR", "study_text", "verify", "VerifyError",
           "write_report"]
