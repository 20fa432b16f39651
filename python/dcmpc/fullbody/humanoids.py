"""Real humanoid models from the ``example-robot-data`` package (PyPI), loaded at run time into
MuJoCo (``mujoco.MjSpec``) and Pinocchio from the *same* URDF text: nothing of them is committed here.

* Unitree G1 29-DoF rev 1.0 (``g1_description``, BSD-3-Clause);
* PAL Talos (``talos_data/robots/talos_reduced.urdf``; the URDF headers say CC BY-NC-ND 3.0, so no
  file derived from it is stored: the model is rebuilt from the installed package on every run).

MuJoCo side: a free joint on the root body, a floor, one torque motor per joint with the URDF's
``effort`` limit as force and control range, the sole contact points (G1: the URDF's four collision
spheres; Talos: four spheres of radius ``SOLE_SPHERE_RADIUS`` at the corners of the lowest face of the
foot's collision mesh, which then stops colliding), self-collision off (robot geoms contype 2 /
conaffinity 1, floor 1 / 2), 1 ms time step, ``implicitfast``. The same rotor armature
``HumanoidSpec.armature`` is given to both models, so their joint-space mass matrices agree.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np

SOLE_SPHERE_RADIUS = 0.005  # [m] contact spheres at the sole corners (G1's URDF uses the same radius)
MISSING_MODELS_HINT = ("the humanoid models need the packages 'pin' and 'example-robot-data': "
                       "pip install 'dcmpc[fullbody]'")


@dataclass(frozen=True)
class HumanoidSpec:
    """What the URDF does not say: which links are the feet, the walking posture, the flywheel joints."""
    name: str
    urdf: str                       # path inside example-robot-data's robots/ folder
    licence: str
    root: str                       # root link (gets the free joint)
    feet: Tuple[str, str]           # links carrying the sole contacts (left, right)
    torso: str                      # upper-body link whose orientation the torso task holds
    waist_roll: Optional[str]       # joint that rolls the upper body (None: lateral hip strategy off)
    waist_pitch: Optional[str]      # joint that pitches the upper body
    ankle_pitch: Tuple[str, str]
    ankle_roll: Tuple[str, str]
    posture: Tuple[Tuple[str, float], ...]  # walking posture [rad]; joints not named are 0
    posture_srdf: Optional[Tuple[str, str]] = None  # (srdf path, group_state) read from the package
    armature: float = 0.01          # [kg m^2] rotor inertia added to every joint in both models
    step_length: float = 0.10       # [m] nominal stride of the straight walk
    step_duration: float = 0.6      # [s] nominal single-support duration


_G1_LEG = (("hip_pitch", -0.312), ("knee", 0.669), ("ankle_pitch", -0.363))
HUMANOIDS: Dict[str, HumanoidSpec] = {
    "g1": HumanoidSpec(
        name="g1", urdf="g1_description/urdf/g1_29dof_rev_1_0.urdf", licence="BSD-3-Clause (Unitree)",
        root="pelvis", feet=("left_ankle_roll_link", "right_ankle_roll_link"), torso="torso_link",
        waist_roll="waist_roll_joint", waist_pitch="waist_pitch_joint",
        ankle_pitch=("left_ankle_pitch_joint", "right_ankle_pitch_joint"),
        ankle_roll=("left_ankle_roll_joint", "right_ankle_roll_joint"),
        posture=tuple((f"{s}_{j}_joint", a) for s in ("left", "right") for j, a in _G1_LEG)
        + (("left_shoulder_roll_joint", 0.2), ("right_shoulder_roll_joint", -0.2),
           ("left_elbow_joint", 0.6), ("right_elbow_joint", 0.6)),
        step_length=0.10, step_duration=0.6),
    "talos": HumanoidSpec(
        name="talos", urdf="talos_data/robots/talos_reduced.urdf", licence="CC BY-NC-ND 3.0 (URDF headers)",
        root="base_link", feet=("leg_left_6_link", "leg_right_6_link"), torso="torso_2_link",
        waist_roll=None, waist_pitch="torso_2_joint",
        ankle_pitch=("leg_left_5_joint", "leg_right_5_joint"), ankle_roll=("leg_left_6_joint", "leg_right_6_joint"),
        posture=(), posture_srdf=("talos_data/srdf/talos.srdf", "half_sitting"),
        step_length=0.15, step_duration=0.8),
}


def names() -> List[str]:
    return list(HUMANOIDS)


def spec(name: str) -> HumanoidSpec:
    if name not in HUMANOIDS:
        from ..errors import ScenarioError

        raise ScenarioError("fullbody.robot", f"must be one of {', '.join(HUMANOIDS)} or gazelle-like, got {name!r}")
    return HUMANOIDS[name]


def robots_folder() -> str:
    """The installed ``example-robot-data`` robots/ folder (a cmeel package: data only, no loader)."""
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as exc:
        raise ImportError(MISSING_MODELS_HINT) from exc
    folder = str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))
    if not os.path.isdir(folder):
        raise ImportError(f"example-robot-data has no robots folder at {folder}; " + MISSING_MODELS_HINT)
    return folder


def urdf_text(s: HumanoidSpec) -> str:
    """The URDF with ``package://`` resolved to the installed folder (read, never written to disk)."""
    folder = robots_folder()
    with open(os.path.join(folder, s.urdf), encoding="utf-8") as f:
        text = f.read()
    return text.replace("package://example-robot-data/robots/", folder + "/")


def posture(s: HumanoidSpec) -> Dict[str, float]:
    """Joint name -> angle [rad] of the walking posture (from the spec, or the package's SRDF)."""
    if s.posture_srdf is None:
        return dict(s.posture)
    with open(os.path.join(robots_folder(), s.posture_srdf[0]), encoding="utf-8") as f:
        srdf = f.read()
    block = re.search(r'<group_state name="%s".*?</group_state>' % re.escape(s.posture_srdf[1]), srdf, re.S)
    out = {}
    for jn, val in re.findall(r'<joint name="([^"]+)" value="([^"]+)"', block.group(0)):
        vals = val.split()
        if len(vals) == 1:
            out[jn] = float(vals[0])
    return out


def joint_limits(text: str) -> Dict[str, Tuple[float, float, float, float]]:
    """Joint name -> (lower [rad], upper [rad], effort [N m], velocity [rad/s]) of the revolute joints."""
    out = {}
    for m in re.finditer(r'<joint\s+name="([^"]+)"\s+type="(revolute|continuous)"(.*?)</joint>', text, re.S):
        lim = re.search(r"<limit([^>]*)/?>", m.group(3))
        attrs = dict(re.findall(r'(\w+)="([^"]+)"', lim.group(1))) if lim else {}
        out[m.group(1)] = (float(attrs.get("lower", -np.pi)), float(attrs.get("upper", np.pi)),
                           float(attrs.get("effort", 0.0)), float(attrs.get("velocity", 0.0)))
    return out
