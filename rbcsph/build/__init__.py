"""From a case to a running model: the only code that reads a :class:`rbcsph.config.case.Case`."""

from rbcsph.build.simulation import build_simulation, resume_simulation

__all__ = ["build_simulation", "resume_simulation"]
