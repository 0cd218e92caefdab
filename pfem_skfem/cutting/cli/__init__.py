"""The ``pfem-skfem`` command: :mod:`.commands` (run, resume, check, plan, plot) and :mod:`.study`."""

from .commands import main

__all__ = ["main"]
