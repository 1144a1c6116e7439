"""The joint encoders the controller reads (``control.sensors``).

Each joint has two encoders (a UR5 CB3 joint carries a motor-side and an output-side one):

* the motor encoder on the wave-generator shaft, reading the motor angle q_w [rad, motor
  side] with ``motor_counts_per_turn`` counts per motor turn;
* the output encoder on the joint output, reading the link angle q [rad] with
  ``output_counts_per_turn`` counts per joint turn.

A reading is ``round((x + n) / step) * step``: the true angle x plus white Gaussian noise n
(standard deviation ``*_noise_std`` [rad]) quantised to the nearest count (step = 2 pi /
counts [rad]; no rounding for null counts). The noise sequence of a run is drawn once from
``seed`` (reruns are reproducible). With the noise at least a third of a step, the rounding
error of a reading is uniform over one step whatever the signal (the noise dithers it):
RMS step / sqrt(12), white, and independent of the noise; the Kalman filter takes the
measurement variance ``step^2 / 12 + std^2`` (:attr:`SensorsConfig.motor_variance`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ur5_hd.config import N_JOINTS, SensorsConfig


class Encoders(NamedTuple):
    """The twelve encoders of the arm, in reading order ``[q_w (6), q (6)]``.

    Attributes:
        step: (12,) resolution [rad] (0: not quantised).
        noise_std: (12,) additive noise standard deviation [rad].
        seed: Seed of the noise sequence.
    """

    step: np.ndarray
    noise_std: np.ndarray
    seed: int

    @property
    def quantised(self) -> bool:
        """Whether any encoder rounds to counts."""
        return bool((self.step > 0).any())

    @property
    def variance(self) -> np.ndarray:
        """(12,) measurement noise variance step^2 / 12 + std^2 [rad^2]."""
        return self.step ** 2 / 12 + self.noise_std ** 2

    def noise(self, n: int) -> np.ndarray:
        """(n, 12) noise of a run of n samples [rad] (the same for the same seed)."""
        if not (self.noise_std > 0).any():
            return np.zeros((n, 2 * N_JOINTS))
        rng = np.random.default_rng(self.seed)
        return rng.standard_normal((n, 2 * N_JOINTS)) * self.noise_std

    def read(self, x: np.ndarray, noise: np.ndarray) -> np.ndarray:
        """Readings of true angles ``x`` (..., 12) [rad] with ``noise`` (..., 12) [rad]."""
        y = x + noise
        if not self.quantised:
            return y
        step = np.where(self.step > 0, self.step, 1.0)
        return np.where(self.step > 0, np.rint(y / step) * step, y)


def encoders(sensors: SensorsConfig) -> Encoders:
    """The arm's encoders from the ``control.sensors`` section."""
    one = np.ones(N_JOINTS)
    step = np.concatenate([sensors.motor_step * one, sensors.output_step * one])
    std = np.concatenate([sensors.motor_noise_std * one, sensors.output_noise_std * one])
    return Encoders(step, std, int(sensors.seed))


def torque_limits(robot) -> np.ndarray:
    """(6,) motor torque limits [Nm, motor side]: the UR5's joint torque limits
    ``robot.limits.torque`` [Nm, at the output] reflected through the gear, / N."""
    N = np.array([robot.gear(i).ratio for i in range(N_JOINTS)])
    return np.asarray(robot.limits.torque, float) / N
