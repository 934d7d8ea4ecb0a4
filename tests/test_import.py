"""Importing rbcsph has no side effects, and the solver runs in f32 as well.

Both run in subprocesses: this session's Taichi runtime (f64) must not be reset.
"""

import json
import subprocess
import sys
import textwrap


def run_python(code: str) -> str:
    result = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout.strip().splitlines()[-1]


def test_import_initialises_nothing():
    out = run_python(
        """
        import json
        import taichi.lang.impl as impl
        import rbcsph, rbcsph.sph.solver, rbcsph.physics.passes, rbcsph.sph.cell_list, rbcsph.fluids.eos, rbcsph.config.case
        print(json.dumps({"program": impl.get_runtime().prog is not None, "version": rbcsph.__version__}))
        """
    )
    assert json.loads(out) == {"program": False, "version": "0.1.0"}


def test_single_precision_box_runs():
    out = run_python(
        """
        import json
        import numpy as np
        from rbcsph.config.runtime import init_taichi
        init_taichi("cpu", "f32")
        from rbcsph.setup.boxes import periodic_box
        from rbcsph.fluids.eos import IsobaricEOS, LinearLaw
        from rbcsph.physics.options import PhysicsOptions
        from rbcsph.build.simulation import time_step_limits
        from rbcsph.config.schema import Numerics
        from rbcsph.fluids.transport import ConstantTransport
        eos = IsobaricEOS(LinearLaw(density=1.0, expansion=0.01, heat_capacity=1.0, reference_temperature=1.0),
                          pressure=1.0, sound_speed=1.0)
        solver = periodic_box(eos, ConstantTransport(0.02, 0.02), (16, 8), 1.0,
                              temperature=lambda x: 1.0 + 0.01 * np.sin(x[:, 0]),
                              physics=PhysicsOptions.bare(2), time_step=time_step_limits(Numerics()))
        before = solver.totals()
        solver.run(steps=50)
        after = solver.totals()
        print(json.dumps({"dtype": str(solver.get("density").dtype),
                          "finite": bool(np.isfinite(solver.get("velocity")).all()),
                          "entropy_change": after["entropy"] - before["entropy"]}))
        """
    )
    result = json.loads(out)
    assert result["dtype"] == "float32"
    assert result["finite"]
    assert result["entropy_change"] > 0.0  # conduction of the temperature wave
