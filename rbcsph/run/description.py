"""What a run is, in the numbers its loop, its summary and its readers need.

The builder (:mod:`rbcsph.build`) fills a :class:`RunDescription` from the case;
the run writes it as ``run.json`` into its folder, where the renderer and the
plots read it back, so that nothing below the builder reads a case.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from rbcsph.errors import DamagedFile

RUN_FILE = "run.json"


@dataclass(frozen=True)
class RunControl:
    """How far the loop runs and what it does on the way (SI units).

    ``output_interval`` [s] spaces particle frames and health checks; a checkpoint
    every ``checkpoint_every`` outputs, a rendered frame every ``render_every``
    outputs (0: none), a diagnostics row every ``diagnostics_every`` steps.
    ``on_escape``: "fail" or "warn" (a fluid particle beyond a wall surface).
    ``steady_window`` [s] (None: off) and ``steady_tolerance`` end the run once it is
    steady (:mod:`rbcsph.run.steady`).
    """

    t_end: float
    max_steps: int | None
    output_interval: float
    diagnostics_every: int
    checkpoint_every: int
    render_every: int
    on_escape: str
    average_window: float
    steady_window: float | None
    steady_tolerance: float


@dataclass(frozen=True)
class RunDescription:
    """The cell, its plates and its dimensionless numbers, and the case as resolved."""

    case_name: str
    dim: int
    height: float  # m
    widths: tuple  # m, the horizontal extents (the lattice's, which a periodic cell rounds)
    aspect_ratio: float  # the case's width over height
    periodic: bool
    spacing: float  # m, the mean particle spacing dr
    particles_per_height: int
    t_hot: float  # K
    t_cold: float  # K
    rayleigh: float
    prandtl: float
    free_fall_velocity: float  # m/s
    case_resolved: dict = field(default_factory=dict, compare=False)
    physics: dict = field(default_factory=dict, compare=False)  # rbcsph.config.case.physics_keys

    def write(self, directory) -> Path:
        from rbcsph.output.files import write_json

        path = Path(directory) / RUN_FILE
        write_json(path, asdict(self))
        return path

    @classmethod
    def read(cls, directory) -> "RunDescription":
        """The description in ``directory``/run.json (DamagedFile if missing or unreadable)."""
        path = Path(directory) / RUN_FILE
        try:
            data = json.loads(path.read_text())
            data["widths"] = tuple(data["widths"])
            return cls(**data)
        except FileNotFoundError:
            raise DamagedFile(path, "missing: not a run folder of rbcsph") from None
        except (ValueError, TypeError, KeyError, UnicodeDecodeError) as error:
            raise DamagedFile(path, f"damaged run description ({type(error).__name__})") from None
