"""What is drawn from a saved run folder, after (or while) the run writes it: nothing is re-run.

* :mod:`.replot` — the force and field plots of any frame, beside the run's own
  (``pfem-skfem plot``);
* :mod:`.animate` — the frames as an animation with the tool (``pfem-skfem animate``).

Both read only the folder's files (``scene.toml``, ``forces.csv``, ``frames/``) and check them
against its checkpoint through :mod:`pfem_skfem.cutting.run` (folder, checkpoint), below them.
"""

from .animate import animate_run, chip_animation
from .replot import frame_files, plot_run

__all__ = ["animate_run", "chip_animation", "frame_files", "plot_run"]
