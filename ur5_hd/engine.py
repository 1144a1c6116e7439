"""What computed a run: the package's and its numerical dependencies' versions and the code
that computed the gear's forces.

A run's ``metrics.json`` carries this record as ``engine``. Two runs of one scenario agree
bit for bit only on the same engine: another MuJoCo, NumPy or SciPy release, or another
implementation of the forces, sums in another order and moves the results by round-off.
"""

from __future__ import annotations

import platform

import mujoco
import numpy as np
import scipy


def forces() -> str:
    """The implementation of the gear's passive forces: the MuJoCo plugin and its library
    (``plugin ur5_hd.harmonic_drive <library>``; the library's file name is a digest of its
    source, MuJoCo's version, the platform and the compiler). The state feedback is the
    package's one Python law (:class:`ur5_hd.control.controller.Controller`)."""
    from ur5_hd.gear import plugin

    return f"plugin {plugin.NAME} {plugin.load().name}"


def record() -> dict[str, str]:
    """The engine of a run made in this process, for ``metrics.json``."""
    from ur5_hd import __version__

    return {"ur5_hd": __version__, "mujoco": mujoco.__version__, "numpy": np.__version__,
            "scipy": scipy.__version__, "python": platform.python_version(),
            "machine": platform.machine(), "forces": forces()}
