"""Scan ellipse centres and semi-axes for the default trajectory (how configs/default.yaml's
ellipse was chosen).

For each candidate ellipse at the configured height and flange orientation, one lap is
solved with the package's mink IK (``ur5_hd.ik``) on a uniform phase grid, starting from
the home configuration, and the margins are printed:

* ``sigma_min`` -- smallest singular value of the 6x6 flange Jacobian along the lap [m]
  (0 at a singularity; the default guard is ik.min_singular_value);
* ``|q3|min`` -- smallest elbow angle [deg] (the elbow is stretched at q3 = 0);
* ``speed`` -- peak joint speed at the configured angular velocity [deg/s] (UR5: 180);
* ``|q|max`` -- largest joint angle [deg] (UR5: +-360).

    python scripts/scan_ellipse.py [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

from ur5_hd import ik, pose_ik
from ur5_hd import trajectory as tr
from ur5_hd.config import load_scenario
from ur5_hd.errors import TrajectoryError


def lap_margins(sc, center, semi_axes, samples: int = 128):
    """Margins of one lap of the ellipse (see the module docstring), or None if the IK
    fails (unreachable or singular)."""
    import dataclasses

    tcfg = dataclasses.replace(sc.config.trajectory, center=center, semi_axes=semi_axes)
    solver = pose_ik.FlangeIK(sc.robot, sc.config.ik)
    phis = tcfg.start_phase + 2 * np.pi * np.arange(samples) / samples
    try:
        q, jac, _ = ik.solve_path(solver, phis, tr.ellipse_position(tcfg, phis),
                                  tr.orientation(tcfg), ik.initial_guess(sc.config),
                                  first_iterations=sc.config.ik.max_iterations_first)
    except TrajectoryError:
        return None
    dp = np.zeros((samples, 6))
    dp[:, :3] = tr.ellipse_position(tcfg, phis, 1)
    dq = np.linalg.solve(jac, dp[..., None])[..., 0] * tcfg.angular_velocity
    sigma = np.linalg.svd(jac, compute_uv=False)[:, -1].min()
    return float(sigma), float(np.rad2deg(np.abs(q[:, 2]).min())), \
        float(np.rad2deg(np.abs(dq).max())), float(np.rad2deg(np.abs(q).max()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    args = parser.parse_args()
    sc = load_scenario(overrides=args.overrides)
    t = sc.config.trajectory
    print(f"height {t.height} m, orientation rpy {t.orientation_rpy_deg} deg, "
          f"{t.angular_velocity:.4f} rad/s; configured: centre {t.center} m, semi-axes "
          f"{t.semi_axes} m")
    rows = []
    for cx, cy in itertools.product(np.arange(-0.50, -0.05, 0.05), np.arange(-0.35, 0.16, 0.05)):
        for ab in [(0.10, 0.10), (0.15, 0.10), (0.20, 0.10), (0.15, 0.15)]:
            c = (round(float(cx), 3), round(float(cy), 3))
            m = lap_margins(sc, c, ab)
            if m is not None:
                rows.append((c, ab) + m)
    print(f"{'centre [m]':>16} {'semi-axes [m]':>14} {'sigma_min':>9} {'|q3|min':>8} "
          f"{'speed':>7} {'|q|max':>7}")
    for ab in sorted({r[1] for r in rows}):
        best = sorted((r for r in rows if r[1] == ab), key=lambda r: -r[2])[:6]
        for c, ab_, s, q3, v, qm in best:
            print(f"{str(c):>16} {str(ab_):>14} {s:9.3f} {q3:8.1f} {v:7.1f} {qm:7.1f}")
    m = lap_margins(sc, t.center, t.semi_axes, samples=512)
    print("configured ellipse:", "unreachable" if m is None else
          f"sigma_min {m[0]:.3f} m, |q3|min {m[1]:.1f} deg, peak speed {m[2]:.1f} deg/s, "
          f"|q|max {m[3]:.1f} deg")


if __name__ == "__main__":
    main()
