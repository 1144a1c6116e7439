"""The physics step plan: how many MuJoCo steps make one control period.

The identification rigs and the closed loop both advance the physics by whole control
periods, so both take the number of steps from here (neither imports the other for it).
"""

from __future__ import annotations

from ur5_hd.errors import ConfigError


def steps_per_period(timestep: float, control_period: float) -> int:
    """Physics steps per control period [1] for the physics ``timestep``
    (``robot.physics.timestep``) [s] and the ``control_period``
    (``trajectory.sample_period``) [s]: the period must be a whole number of timesteps, else
    a :class:`ConfigError` naming ``robot.physics.timestep``."""
    dt, period = timestep, control_period
    n = int(round(period / dt))
    if n < 1 or abs(n * dt - period) > 1e-9 * period:
        raise ConfigError("robot.physics.timestep.value", dt,
                          f"a divisor of the control period trajectory.sample_period = {period} s "
                          "(a whole number of physics steps per control period)")
    return n
