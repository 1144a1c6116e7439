"""ur5-hd: the UR5 arm with a Harmonic Drive in every joint, simulated in MuJoCo.

Public API (see docs/api.md):

* :func:`load_robot`, :func:`load_scenario` -- validated configs;
* :func:`build_model`, :func:`to_xml` -- the MJCF model (flexible or rigid);
* :class:`Arm`, :func:`make_arm` -- state of the flexible arm: link angles ``q``, motor angles
  ``q_w``, torsions, spring torques, flange pose;
* :class:`StiffnessCurve`, :class:`HarmonicDrive` -- the gear physics.

Importing the package does not change ``os.environ``; ``MUJOCO_GL`` matters only when a
video is rendered (:mod:`ur5_hd.outputs.gl`).
"""

from ur5_hd.outputs import gl as _gl

_gl.import_mujoco()  # with OpenGL off, whatever MUJOCO_GL says; rendering chooses (outputs/gl.py)
from ur5_hd.arm import Arm, FlangePose, make_arm
from ur5_hd.config import load_robot, load_scenario
from ur5_hd.errors import (ConfigError, ModelError, OutputExistsError, SimulationError,
                           TrajectoryError, Ur5HdError)
from ur5_hd.harmonic_drive import HarmonicDrive, StiffnessCurve, drives
from ur5_hd.model import build_model, build_spec, to_xml

__version__ = "0.1.0"

__all__ = [
    "Arm", "ConfigError", "FlangePose", "HarmonicDrive", "ModelError", "OutputExistsError",
    "SimulationError", "StiffnessCurve", "TrajectoryError", "Ur5HdError", "build_model",
    "build_spec", "drives", "load_robot", "load_scenario", "make_arm", "to_xml",
]
