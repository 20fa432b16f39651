"""The MuJoCo biped: loading, joint/actuator indices, leg dimensions, measurements (COM, DCM,
contacts) and the fall test. Dimensions are read from the model (not repeated here)."""
from __future__ import annotations

import os
from typing import Optional

import mujoco
import numpy as np

MODEL_DIR = os.path.join(os.path.dirname(__file__), "models")
DEFAULT_MODEL = os.path.join(MODEL_DIR, "gazelle_like.xml")
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")


class Biped:
    """A loaded biped model and its data (one MjData)."""

    def __init__(self, xml: Optional[str] = None, xml_path: str = DEFAULT_MODEL):
        self.model = mujoco.MjModel.from_xml_string(xml) if xml is not None else mujoco.MjModel.from_xml_path(xml_path)
        m = self.model
        self.data = mujoco.MjData(m)
        self.pelvis = m.body("pelvis").id
        self.torso = m.body("torso").id
        self.feet = {s: m.body(f"{s}_foot").id for s in "lr"}
        self.foot_geoms = {m.geom(f"{s}_foot").id for s in "lr"}
        self._lfoot, self._rfoot = m.geom("l_foot").id, m.geom("r_foot").id
        self.floor = m.geom("floor").id
        self.mass = float(m.body_subtreemass[self.pelvis])
        # leg dimensions from the kinematic tree
        self.hip_offset = {s: m.body_pos[m.body(f"{s}_hip_yaw_link").id].copy() for s in "lr"}
        self.thigh = float(-m.body_pos[m.body("l_shank").id][2])
        self.shank = float(-m.body_pos[m.body("l_ankle_link").id][2])
        self.ankle_height = float(-m.site_pos[m.site("l_sole").id][2])
        foot = m.geom("l_foot")
        self.foot_size = (2.0 * float(foot.size[0]), 2.0 * float(foot.size[1]))
        self.leg_qpos = {s: np.array([m.joint(f"{s}_{j}").qposadr[0] for j in LEG_JOINTS]) for s in "lr"}
        self.leg_ctrl = {s: np.array([m.actuator(f"{s}_{j}").id for j in LEG_JOINTS]) for s in "lr"}
        self.waist_qpos = np.array([m.joint("waist_roll").qposadr[0], m.joint("waist_pitch").qposadr[0]])
        self.waist_dof = np.array([m.joint("waist_roll").dofadr[0], m.joint("waist_pitch").dofadr[0]])
        self.waist_ctrl = np.array([m.actuator("waist_roll").id, m.actuator("waist_pitch").id])
        self._force = np.zeros(6)

    # -- measurements (call after mj_step / mj_forward) ----------------------------------------
    def com(self) -> np.ndarray:
        return self.data.subtree_com[self.pelvis]

    def com_velocity(self) -> np.ndarray:
        """COM velocity [m/s] (runs mj_subtreeVel)."""
        mujoco.mj_subtreeVel(self.model, self.data)
        return self.data.subtree_linvel[self.pelvis]

    def foot_forces(self, out: np.ndarray) -> np.ndarray:
        """Per foot: vertical contact force [N] and the ZMP moment sums; out (2, 3): fz, fz*x, fz*y.
        Counts every contact of a foot with a world geom (the floor and the debris blocks); fz is
        the world-z component of the contact force (the contact frame's rows rotated to world)."""
        out[:] = 0.0
        m, d = self.model, self.data
        bodyid = m.geom_bodyid
        for i in range(d.ncon):
            c = d.contact[i]
            if bodyid[c.geom1] == 0:
                g = c.geom2
            elif bodyid[c.geom2] == 0:
                g = c.geom1
            else:
                continue
            k = 0 if g == self._lfoot else (1 if g == self._rfoot else -1)
            if k < 0:
                continue
            mujoco.mj_contactForce(m, d, i, self._force)
            f = self._force
            fr = c.frame  # rows: normal, tangent 1, tangent 2 (world)
            fz = abs(f[0] * fr[2] + f[1] * fr[5] + f[2] * fr[8])
            out[k, 0] += fz
            out[k, 1] += fz * c.pos[0]
            out[k, 2] += fz * c.pos[1]
        return out

    def non_foot_ground_contact(self) -> Optional[str]:
        """Name of a body other than a foot touching the floor (or a debris block), else None."""
        m, d = self.model, self.data
        for i in range(d.ncon):
            c = d.contact[i]
            for g, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if m.geom_bodyid[g] == 0 and m.geom_bodyid[other] != 0 and other not in self.foot_geoms:
                    return m.body(m.geom_bodyid[other]).name
        return None
