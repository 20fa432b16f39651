"""One humanoid in two libraries: the MuJoCo plant (``mujoco.MjSpec`` from the package's URDF) and the
Pinocchio model of the controller (the same URDF text, free-flyer root), with the maps between them.

State conventions (the perfect floating-base estimate is read from the simulator):
MuJoCo free joint qpos = (p, quat w x y z), qvel = (v_world, omega_body); Pinocchio q = (p, quat x y z w),
v = (R^T v_world, omega_body); the joints are matched by name.
"""
from __future__ import annotations

import re
from typing import Dict, List, Optional

import numpy as np

from .humanoids import SOLE_SPHERE_RADIUS, HumanoidSpec, joint_limits, posture, spec, urdf_text

_COMPILER = ('<mujoco><compiler strippath="false" discardvisual="true" balanceinertia="true" '
             'fusestatic="false"/></mujoco>')


def _mj_spec(text: str):
    import mujoco

    return mujoco.MjSpec.from_string(re.sub(r"(<robot[^>]*>)", r"\1" + _COMPILER, text, count=1))


def _mesh_sole_points(m, body_name: str) -> np.ndarray:
    """Corners (4, 3) of the lowest face of a body's collision meshes, in the body frame [m]."""
    import mujoco

    b = m.body(body_name).id
    verts = []
    for g in range(m.ngeom):
        if m.geom_bodyid[g] != b or m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        mid = m.geom_dataid[g]
        v = m.mesh_vert[m.mesh_vertadr[mid]:m.mesh_vertadr[mid] + m.mesh_vertnum[mid]]
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, m.geom_quat[g])
        verts.append(v @ R.reshape(3, 3).T + m.geom_pos[g])
    v = np.vstack(verts)
    z = v[:, 2].min()
    low = v[v[:, 2] < z + 0.002]
    x0, x1, y0, y1 = low[:, 0].min(), low[:, 0].max(), low[:, 1].min(), low[:, 1].max()
    return np.array([[x0, y0, z], [x0, y1, z], [x1, y0, z], [x1, y1, z]])


class Humanoid:
    """``Humanoid("g1")``: ``model``/``data`` (MuJoCo), ``pin_model``/``pin_data`` (Pinocchio), the
    sole contact points of each foot in its link frame (``sole_points[side]``, (4, 3), at the contact
    surface), torque limits ``tau_max`` (Pinocchio joint order), index maps and state conversion."""

    def __init__(self, name: str, debris_xml: Optional[List[dict]] = None):
        import mujoco
        import pinocchio as pin

        self.spec: HumanoidSpec = spec(name)
        self.debris_xml = list(debris_xml or [])
        s = self.spec
        text = urdf_text(s)
        limits = joint_limits(text)
        # -- MuJoCo ---------------------------------------------------------------------------
        ms = _mj_spec(text)
        if s.name == "talos":  # sole spheres at the corners of the foot mesh's lowest face
            m0 = ms.compile()
            sole = {f: _mesh_sole_points(m0, f) for f in s.feet}
            ms = _mj_spec(text)
        ms.option.timestep = 0.001
        ms.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        ms.body(s.root).add_freejoint(name="root")
        for g in ms.geoms:
            g.contype, g.conaffinity = 2, 1
        for f in s.feet:
            body = ms.body(f)
            if s.name == "talos":
                for g in body.geoms:
                    g.contype, g.conaffinity = 0, 0
                for k, p in enumerate(sole[f]):
                    body.add_geom(name=f"{f}_sole{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                                  size=[SOLE_SPHERE_RADIUS, 0, 0], pos=p + (0, 0, SOLE_SPHERE_RADIUS),
                                  contype=2, conaffinity=1)
        ms.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                              contype=1, conaffinity=2, friction=[1.0, 0.005, 0.0001])
        if debris_xml:  # blocks on the floor; each sole gets a box that touches the blocks only (debris.py)
            from .debris import (BLOCK_CONAFFINITY, BLOCK_CONTYPE, SOLE_BOX_CONAFFINITY, SOLE_BOX_CONTYPE,
                                 SOLE_BOX_THICKNESS)

            for f in s.feet:
                body = ms.body(f)
                pts = np.array([np.asarray(g.pos) - (0, 0, g.size[0]) for g in body.geoms
                                if g.type == mujoco.mjtGeom.mjGEOM_SPHERE and g.contype != 0])
                r = max(float(g.size[0]) for g in body.geoms if g.type == mujoco.mjtGeom.mjGEOM_SPHERE)
                lo, hi = pts.min(axis=0) - (r, r, 0), pts.max(axis=0) + (r, r, 0)
                half = 0.5 * (hi - lo)
                body.add_geom(name=f"{f}_sole_box", type=mujoco.mjtGeom.mjGEOM_BOX,
                              size=[half[0], half[1], 0.5 * SOLE_BOX_THICKNESS],
                              pos=[0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2] + 0.5 * SOLE_BOX_THICKNESS],
                              contype=SOLE_BOX_CONTYPE, conaffinity=SOLE_BOX_CONAFFINITY, density=0.0,
                              rgba=[0.3, 0.3, 0.3, 0.0])
            for blk in debris_xml:
                ms.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, contype=BLOCK_CONTYPE,
                                      conaffinity=BLOCK_CONAFFINITY, **blk)
        self.joint_names = [j.name for j in ms.joints if j.name != "root"]
        for j in ms.joints:
            if j.name == "root":
                continue
            j.armature = s.armature
            e = limits[j.name][2]
            a = ms.add_actuator()
            a.name, a.target, a.trntype = j.name, j.name, mujoco.mjtTrn.mjTRN_JOINT
            a.gainprm[0] = 1.0
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.ctrlrange = [-e, e]
        self.model = ms.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.floor = m.geom("floor").id
        # -- Pinocchio --------------------------------------------------------------------------
        pm = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
        pm.armature[6:] = s.armature
        self.pin_model, self.pin_data = pm, pm.createData()
        pin_joints = [pm.names[i] for i in range(2, pm.njoints)]
        if sorted(pin_joints) != sorted(self.joint_names):
            raise RuntimeError(f"{name}: MuJoCo and Pinocchio joints differ")
        self.pin_joint_names = pin_joints
        self.mj_qadr = np.array([m.joint(n).qposadr[0] for n in pin_joints])
        self.mj_dadr = np.array([m.joint(n).dofadr[0] for n in pin_joints])
        self.mj_act = np.array([m.actuator(n).id for n in pin_joints])
        self.tau_max = np.array([limits[n][2] for n in pin_joints])
        self.v_max = np.array([limits[n][3] for n in pin_joints])
        self.q_lower = np.array([limits[n][0] for n in pin_joints])
        self.q_upper = np.array([limits[n][1] for n in pin_joints])
        self.nv = pm.nv
        self.foot_frames = [pm.getFrameId(f) for f in s.feet]
        self.torso_frame = pm.getFrameId(s.torso)
        self.root_frame = pm.getFrameId(s.root)
        self.foot_bodies = [m.body(f).id for f in s.feet]
        self.sole_points = []
        for f in s.feet:  # contact points at the sole surface: sphere centre minus the radius along z
            b = m.body(f).id
            pts = [m.geom_pos[g] - (0, 0, m.geom_size[g][0]) for g in range(m.ngeom)
                   if m.geom_bodyid[g] == b and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
                   and m.geom_contype[g] != 0]
            self.sole_points.append(np.array(pts))
        self.foot_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] in self.foot_bodies}
        self._is_foot_geom = np.array([g in self.foot_geoms for g in range(m.ngeom)], dtype=bool)
        self.mass = float(sum(pm.inertias[i].mass for i in range(pm.njoints)))
        self.posture = posture(s)
        self.q_posture = np.array([self.posture.get(n, 0.0) for n in pin_joints])
        self.dof_index = {n: 6 + i for i, n in enumerate(pin_joints)}  # joint name -> Pinocchio v index
        self._q = np.zeros(pm.nq)
        self._v = np.zeros(pm.nv)
        self._quat_conj = np.zeros(4)
        self._vtmp = np.zeros(3)

    # -- state ------------------------------------------------------------------------------------
    def pin_state(self):
        """(q, v) of Pinocchio from MuJoCo's qpos/qvel (the perfect floating-base estimate); views
        into buffers reused every call."""
        import mujoco

        d, q, v = self.data, self._q, self._v
        q[:3] = d.qpos[:3]
        w, x, y, z = d.qpos[3:7]
        q[3:7] = (x, y, z, w)
        q[7:] = d.qpos[self.mj_qadr]
        # the world linear velocity into the base frame: R^T v (mju_rotVecQuat with the conjugate)
        self._quat_conj[0] = w
        self._quat_conj[1:] = (-x, -y, -z)
        mujoco.mju_rotVecQuat(self._vtmp, d.qvel[:3], self._quat_conj)
        v[:3] = self._vtmp
        v[3:6] = d.qvel[3:6]
        v[6:] = d.qvel[self.mj_dadr]
        return q, v

    def set_mujoco_state(self, q: np.ndarray, v: Optional[np.ndarray] = None) -> None:
        d = self.data
        d.qpos[:3] = q[:3]
        d.qpos[3:7] = (q[6], q[3], q[4], q[5])
        d.qpos[self.mj_qadr] = q[7:]
        d.qvel[:] = 0.0
        if v is not None:
            d.qvel[:3] = self.rotation_matrix(d.qpos[3:7]) @ v[:3]
            d.qvel[3:6] = v[3:6]
            d.qvel[self.mj_dadr] = v[6:]

    def apply_torques(self, tau_joints: np.ndarray) -> None:
        """Joint torques [N m] (Pinocchio order, clipped to the URDF effort limits by MuJoCo's ctrlrange)."""
        self.data.ctrl[self.mj_act] = tau_joints

    @staticmethod
    def rotation_matrix(quat_wxyz) -> np.ndarray:
        w, x, y, z = quat_wxyz
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])

    def standing_configuration(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> np.ndarray:
        """Pinocchio q of the walking posture with both soles flat on the floor (z = 0), the midpoint
        of the ankles above (x, y), the robot turned by ``yaw`` [rad] about the vertical there."""
        import pinocchio as pin

        pm, pd = self.pin_model, self.pin_data
        q = pin.neutral(pm)
        q[7:] = self.q_posture
        pin.framesForwardKinematics(pm, pd, q)
        z = [pd.oMf[f].act(p)[2] for f, pts in zip(self.foot_frames, self.sole_points) for p in pts]
        mid = 0.5 * (pd.oMf[self.foot_frames[0]].translation + pd.oMf[self.foot_frames[1]].translation)
        q[0] += x - mid[0]
        q[1] += y - mid[1]
        q[2] -= min(z)
        if yaw != 0.0:  # turn the whole robot about the vertical through (x, y)
            c, sn = np.cos(yaw), np.sin(yaw)
            dx, dy = q[0] - x, q[1] - y
            q[0], q[1] = x + c * dx - sn * dy, y + sn * dx + c * dy
            q[3:7] = (0.0, 0.0, np.sin(0.5 * yaw), np.cos(0.5 * yaw))  # (x, y, z, w); the neutral base is upright
        return q

    def non_foot_ground_contact(self) -> Optional[str]:
        """The name of the first body other than a foot that touches a world geom, or None."""
        m, d = self.model, self.data
        if d.ncon == 0:
            return None
        con = d.contact  # the arrays of all active contacts at once
        g1, g2 = con.geom1, con.geom2
        b1, b2 = m.geom_bodyid[g1], m.geom_bodyid[g2]
        bad1 = (b1 == 0) & (b2 != 0) & ~self._is_foot_geom[g2]  # geom1 on the world, geom2 not a foot
        bad2 = (b2 == 0) & (b1 != 0) & ~self._is_foot_geom[g1]
        hit = np.flatnonzero(bad1 | bad2)
        if hit.size == 0:
            return None
        i = hit[0]
        return m.body(int(b2[i] if bad1[i] else b1[i])).name


def model_summary(h: Humanoid) -> Dict[str, object]:
    return {"robot": h.spec.name, "licence": h.spec.licence, "nq_mujoco": int(h.model.nq), "nv": int(h.nv),
            "actuators": int(h.model.nu), "mass_kg": h.mass}


def render_model(name: str, debris_xml: Optional[List[dict]] = None):
    """A MuJoCo model of humanoid ``name`` **for rendering only**: the URDF's visual meshes kept (the
    simulated model discards them), the same free joint and joints in the same order (so the simulated
    qpos can be copied into it), the floor and the debris blocks; no actuators, nothing collides."""
    import mujoco

    s = spec(name)
    text = urdf_text(s)
    ms = mujoco.MjSpec.from_string(re.sub(r"(<robot[^>]*>)", r"\1" + _COMPILER.replace('discardvisual="true"',
                                                                                        'discardvisual="false"'),
                                          text, count=1))
    ms.body(s.root).add_freejoint(name="root")
    for g in ms.geoms:
        g.contype, g.conaffinity = 0, 0
        if g.group == 1:  # the visual meshes: shown in the default group 0, the collision ones hidden
            g.group = 0
        else:
            g.group = 3
    ms.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                   rgb1=[0.82, 0.84, 0.87], rgb2=[0.70, 0.73, 0.77], width=512, height=512)
    ms.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                   rgb1=[0.75, 0.82, 0.9], rgb2=[0.25, 0.3, 0.38], width=256, height=256)
    mat = ms.add_material(name="grid")
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    mat.texrepeat = [8, 8]
    ms.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], contype=0,
                          conaffinity=0, material="grid")
    ms.visual.headlight.ambient = [0.35, 0.35, 0.35]
    ms.visual.headlight.diffuse = [0.55, 0.55, 0.55]
    for blk in debris_xml or []:
        ms.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, contype=0, conaffinity=0, **blk)
    ms.visual.global_.offwidth, ms.visual.global_.offheight = 1280, 720
    light = ms.worldbody.add_light()
    light.pos, light.dir, light.type = [0.0, -1.0, 3.0], [0.0, 0.3, -1.0], mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    return ms.compile()
