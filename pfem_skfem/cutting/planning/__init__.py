"""Before a run: what it will cost, whether it can run here, which scheme is faster.

* :mod:`.run_model` — the cost of a whole cut from the cost of its first steps;
* :mod:`.budget` — the run model at nominal costs, the memory estimate, the refusal of a run
  that cannot run here (``pfem-skfem check``);
* :mod:`.recommend` — calibration segments of both schemes on the scene and the recommendation
  (``pfem-skfem plan``).
"""

from .run_model import Calibration, Prediction, nominal_calibration, particles_at, predict
from .budget import Estimate, OutOfMemory, TooLong, estimate, format_duration, preflight
from .recommend import calibrate, describe, plan

__all__ = ["calibrate", "Calibration", "describe", "estimate", "Estimate", "format_duration",
           "nominal_calibration", "OutOfMemory", "particles_at", "plan", "predict", "Prediction",
           "preflight", "TooLong"]
