"""The ``pfem-skfem`` command: :mod:`.commands` (run, resume, check, plot, animate, plan),
:mod:`pfem_skfem.cutting.cli.study` and :mod:`pfem_skfem.cutting.cli.verify`."""

from .commands import main

__all__ = ["main"]
