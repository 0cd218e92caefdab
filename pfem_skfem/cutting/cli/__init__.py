"""The ``pfem-skfem`` command: :mod:`.commands` (run, resume, check, plan, plot), :mod:`.study`
and :mod:`.verify`."""

from .commands import main

__all__ = ["main"]
