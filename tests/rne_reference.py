"""An independent recursive Newton-Euler for the UR5, written from the seed's DH table and
Table 1 only (no MuJoCo, no ur5_hd), used by the tests as a second derivation.

DH convention of the seed (section 1): H_i^{i-1} = Tz(d_i) Rz(q_i) Tx(a_i) Rx(alpha_i); link i
carries frame i, its centre of mass ``com[i]`` and its inertia ``inertia[i]`` (about the
centre of mass, axes of frame i). Joint i turns about z_{i-1} through o_{i-1}.

:func:`rne` returns the joint torques tau = M(q) ddq + c(q, dq) + G(q) [Nm] for gravity
``g`` [m/s^2] (a 3-vector in frame 0), all in the world frame: forward pass for the angular
velocity/acceleration and the acceleration of each joint axis point, backward pass for the
force and the moment about o_{i-1}, projected on z_{i-1}. Gravity is included as an upward
acceleration -g of the base.

A payload is a seventh rigid body fixed in frame 6 (mass, centre of mass in frame 6,
inertia about it in frame 6's axes): it moves with link 6, so its inertial force and moment
are added to link 6's in the backward pass.
"""

from __future__ import annotations

import numpy as np

from ur5_analytic_ik import dh_transform  # Tz(d) Rz(q) Tx(a) Rx(alpha), the seed's DH


def frames(dh, q) -> list[np.ndarray]:
    """World poses H_0^i of frames 0..6 at joint angles q [rad]."""
    d, a, alpha = dh
    out = [np.eye(4)]
    for i in range(6):
        out.append(out[-1] @ dh_transform(d[i], q[i], a[i], alpha[i]))
    return out


def rne(dh, links, q, dq, ddq, g, payload=None) -> np.ndarray:
    """Joint torques [Nm] (6,) of the rigid arm.

    Args:
        dh: (d [m], a [m], alpha [rad]) sequences of 6.
        links: six (mass [kg], com [m] (3,) in frame i, inertia [kg m^2] (3, 3) about the
            CoM in frame i).
        q, dq, ddq: joint angles [rad], velocities [rad/s], accelerations [rad/s^2].
        g: gravity vector in frame 0 [m/s^2].
        payload: None, or (mass [kg], com [m] (3,) in frame 6, inertia [kg m^2] (3, 3)
            about its CoM in frame 6) of a body fixed to link 6.
    """
    H = frames(dh, q)
    w = np.zeros(3)
    wd = np.zeros(3)
    acc = -np.asarray(g, dtype=float)   # acceleration of o_0 (gravity as base acceleration)
    data = []
    for i in range(6):
        z, o = H[i][:3, 2], H[i][:3, 3]           # axis z_{i-1} and point o_{i-1}
        R, o_next = H[i + 1][:3, :3], H[i + 1][:3, 3]
        mass, com, inertia = links[i]
        w_prev = w
        w = w_prev + dq[i] * z
        wd = wd + ddq[i] * z + np.cross(w_prev, dq[i] * z)
        rc = R @ np.asarray(com) + o_next - o       # CoM relative to o_{i-1}
        re = o_next - o                              # o_i relative to o_{i-1}
        ac = acc + np.cross(wd, rc) + np.cross(w, np.cross(w, rc))
        acc = acc + np.cross(wd, re) + np.cross(w, np.cross(w, re))
        Iw = R @ np.asarray(inertia) @ R.T
        extra = None
        if i == 5 and payload is not None:
            pm, pc, pI = payload
            rp = R @ np.asarray(pc, float) + o_next - o     # payload CoM relative to o_5
            ap = ac - np.cross(wd, rc) - np.cross(w, np.cross(w, rc)) \
                + np.cross(wd, rp) + np.cross(w, np.cross(w, rp))
            extra = (pm, rp, ap, R @ np.asarray(pI, float) @ R.T)
        data.append((z, rc, re, mass, ac, Iw, w.copy(), wd.copy(), extra))
    tau = np.zeros(6)
    f_next = np.zeros(3)
    n_next = np.zeros(3)                             # moment about o_i from link i+1
    for i in reversed(range(6)):
        z, rc, re, mass, ac, Iw, w, wd, extra = data[i]
        f = mass * ac + f_next
        n = (Iw @ wd + np.cross(w, Iw @ w) + np.cross(rc, mass * ac)
             + n_next + np.cross(re, f_next))
        if extra is not None:
            pm, rp, ap, pI = extra
            f = f + pm * ap
            n = n + pI @ wd + np.cross(w, pI @ w) + np.cross(rp, pm * ap)
        tau[i] = n @ z
        f_next, n_next = f, n
    return tau


def mass_matrix(dh, links, q, payload=None) -> np.ndarray:
    """M(q) [kg m^2] column by column: M e_k = rne(q, 0, e_k, g = 0)."""
    return np.column_stack([rne(dh, links, q, np.zeros(6), np.eye(6)[k], np.zeros(3), payload)
                            for k in range(6)])


def gravity(dh, links, q, g, payload=None) -> np.ndarray:
    """G(q) [Nm]: the torques that hold the arm at rest (rne with dq = ddq = 0)."""
    return rne(dh, links, q, np.zeros(6), np.zeros(6), g, payload)
