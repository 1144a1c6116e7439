"""The 3D replay of a run for ``report.html``: the model's link and rotor geoms as one
triangle mesh, and their world poses at the replay's frames.

The geoms are the boxes and cylinders of the MuJoCo model (``ur5_hd.model.build_model`` of
the run's robot) that hang from the arm's bodies (the world's floor and the slip elements'
bodies carry none). Each geom becomes a mesh in its own frame (a box's 8 corners, a
cylinder's two rings of :data:`CYLINDER_SEGMENTS` points); the page places it with the
geom's world position and rotation matrix at each frame, so the file holds one pose per
geom and frame instead of every vertex. The poses come from ``mj_kinematics`` with the
recorded motor angles ``q_w / N`` and link angles ``q`` of ``results.npz`` set on the
``motor<i>`` and ``spring<i>`` joints (the spring joint's angle is the torsion
``q_w / N - q``).
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from ur5_hd.config import N_JOINTS

#: points on each ring of a cylinder's mesh
CYLINDER_SEGMENTS = 16
#: at most this many replay frames (the motion is sampled evenly in time)
MAX_FRAMES = 300
#: replay frames per second of simulated time, when the run is short enough for it
FRAME_RATE = 25.0


class Geometry(NamedTuple):
    """The arm's geoms as one mesh: ``vertices`` (V, 3) in each geom's own frame [m],
    ``geom_of_vertex`` (V,) the geom (row of the poses) that places each vertex, the
    triangles ``faces`` (F, 3) as vertex indices, ``face_rgb`` (F,) CSS colours, ``names``
    the geoms' names."""

    vertices: np.ndarray
    geom_of_vertex: np.ndarray
    faces: np.ndarray
    face_rgb: list[str]
    names: list[str]


def _box(half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                       float) * half
    # two triangles per face; corner index = 4 * (x > 0) + 2 * (y > 0) + (z > 0)
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],     # x = -, +
                      [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],     # y = -, +
                      [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])    # z = -, +
    return corners, faces


def _cylinder(radius: float, half_height: float, n: int = CYLINDER_SEGMENTS):
    a = 2 * np.pi * np.arange(n) / n
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)
    verts = np.vstack([np.c_[ring, np.full(n, -half_height)], np.c_[ring, np.full(n, half_height)],
                       [[0, 0, -half_height], [0, 0, half_height]]])
    k = np.arange(n)
    k1 = (k + 1) % n
    side = np.vstack([np.c_[k, k1, n + k1], np.c_[k, n + k1, n + k]])
    caps = np.vstack([np.c_[np.full(n, 2 * n), k1, k], np.c_[np.full(n, 2 * n + 1), n + k, n + k1]])
    return verts, np.vstack([side, caps])


def arm_geoms(model: mujoco.MjModel) -> list[int]:
    """Ids of the boxes and cylinders on the arm's bodies (not the world's, which holds the
    floor), in model order."""
    kinds = (int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_CYLINDER))
    return [g for g in range(model.ngeom)
            if int(model.geom_type[g]) in kinds and model.geom_bodyid[g] != 0
            and model.geom_rgba[g, 3] > 0]


def geometry(model: mujoco.MjModel, geoms: list[int]) -> Geometry:
    """The mesh of ``geoms`` (see :class:`Geometry`)."""
    verts, owner, faces, colours, names = [], [], [], [], []
    n = 0
    for row, g in enumerate(geoms):
        size = model.geom_size[g]
        if int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_BOX):
            v, f = _box(size)
        else:
            v, f = _cylinder(float(size[0]), float(size[1]))
        r, gr, b = (np.clip(model.geom_rgba[g, :3], 0, 1) * 255).round().astype(int)
        verts.append(v)
        owner.append(np.full(len(v), row))
        faces.append(f + n)
        colours += [f"rgb({r},{gr},{b})"] * len(f)
        names.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}")
        n += len(v)
    return Geometry(np.vstack(verts), np.concatenate(owner), np.vstack(faces), colours, names)


def frame_indices(t: np.ndarray, max_frames: int = MAX_FRAMES,
                  rate: float = FRAME_RATE) -> np.ndarray:
    """Sample indices of the replay's frames: evenly spaced in time at ``rate`` frames per
    simulated second, at most ``max_frames``, the first and last sample included."""
    n = len(t)
    count = int(min(max_frames, max(2, round((t[-1] - t[0]) * rate) + 1), n))
    want = np.linspace(t[0], t[-1], count)
    return np.unique(np.clip(np.searchsorted(t, want), 0, n - 1))


def joint_qpos(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """qpos addresses of the joints ``motor1..6`` and ``spring1..6``."""
    def adr(name):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise ValueError(f"the model has no joint '{name}' (the replay sets the motor and "
                             "spring joints' angles)")
        return model.jnt_qposadr[j]

    return (np.array([adr(f"motor{i + 1}") for i in range(N_JOINTS)]),
            np.array([adr(f"spring{i + 1}") for i in range(N_JOINTS)]))


def poses(model: mujoco.MjModel, geoms: list[int], q: np.ndarray,
          theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions (K, G, 3) [m] and rotation matrices (K, G, 3, 3) of ``geoms`` at K
    frames of link angles ``q`` (K, 6) and motor angles ``theta = q_w / N`` (K, 6) [rad]."""
    motor, spring = joint_qpos(model)
    data = mujoco.MjData(model)
    pos = np.empty((len(q), len(geoms), 3))
    rot = np.empty((len(q), len(geoms), 3, 3))
    for k in range(len(q)):
        data.qpos[:] = model.qpos0
        data.qpos[motor] = theta[k]
        data.qpos[spring] = theta[k] - q[k]
        mujoco.mj_kinematics(model, data)
        pos[k] = data.geom_xpos[geoms]
        rot[k] = data.geom_xmat[geoms].reshape(-1, 3, 3)
    return pos, rot


def place(geo: Geometry, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """World coordinates (V, 3) of the mesh's vertices for one frame's poses (G, 3) and
    (G, 3, 3) -- what the page computes in JavaScript for each frame."""
    R = rot[geo.geom_of_vertex]
    return np.einsum("vij,vj->vi", R, geo.vertices) + pos[geo.geom_of_vertex]
