"""``python -m rbcsph.sweep.launch ARGS``: a sweep member's process, ``python -m rbcsph ARGS``
that also ends (SIGTERM: checkpoint, exit 143) when the Dask worker that started it dies.

Members run in their own session (rbcsph/sweep/member.py), out of reach of the terminal's
Ctrl-C, so without this a worker killed by a second Ctrl-C or by its nanny would leave
the run writing into its folder while a re-run sweep resumes the same folder.
"""

from __future__ import annotations

import os
import signal
import sys


def die_with_parent() -> None:
    """Ask Linux to send SIGTERM when the parent exits (prctl PR_SET_PDEATHSIG); elsewhere a no-op."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        parent = os.getppid()
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        if os.getppid() != parent:  # the parent died before the request: nobody to tell
            os.kill(os.getpid(), signal.SIGTERM)
    except (OSError, AttributeError):
        pass


if __name__ == "__main__":
    die_with_parent()
    from rbcsph.cli import main

    raise SystemExit(main(sys.argv[1:]))
