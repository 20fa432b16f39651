"""Analytic inverse kinematics of a 6-DoF leg (hip yaw-roll-pitch, knee pitch, ankle pitch-roll;
hip and ankle axes intersecting; straight leg at q = 0), after Kajita et al., *Introduction to
Humanoid Robotics*, Sec. 2.5. Frames: x forward, y left, z up. Allocation-light: scalar math.

| argument   | unit | meaning                                                  |
|------------|------|----------------------------------------------------------|
| hip        | m    | hip joint centre (world)                                 |
| pelvis_rot | -    | pelvis orientation (3x3, world)                          |
| ankle      | m    | ankle joint centre (world)                               |
| foot_rot   | -    | foot orientation (3x3, world)                            |
| thigh      | m    | hip-knee length (> 0)                                    |
| shank      | m    | knee-ankle length (> 0)                                  |

Returns (hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll) [rad]; an unreachable
ankle is clamped to the fully stretched leg.
"""
from __future__ import annotations

import math

import numpy as np


def leg_ik(hip: np.ndarray, pelvis_rot: np.ndarray, ankle: np.ndarray, foot_rot: np.ndarray,
           thigh: float, shank: float, out: np.ndarray) -> np.ndarray:
    """Write the six joint angles into ``out`` (length >= 6) and return it."""
    # hip as seen from the ankle, in the foot frame
    d = hip - ankle
    r = foot_rot.T @ d
    rx, ry, rz = float(r[0]), float(r[1]), float(r[2])
    c = math.sqrt(rx * rx + ry * ry + rz * rz)
    a, b = thigh, shank
    cmax = a + b - 1e-9
    if c > cmax:
        c = cmax
    c5 = (c * c - a * a - b * b) / (2.0 * a * b)
    c5 = min(1.0, max(-1.0, c5))
    knee = math.acos(c5)  # 0 = straight leg
    q6a = math.asin(min(1.0, max(-1.0, (a / c) * math.sin(math.pi - knee))))
    ankle_roll = math.atan2(ry, rz)
    if ankle_roll > 0.5 * math.pi:
        ankle_roll -= math.pi
    elif ankle_roll < -0.5 * math.pi:
        ankle_roll += math.pi
    ankle_pitch = -math.atan2(rx, math.copysign(1.0, rz) * math.sqrt(ry * ry + rz * rz)) - q6a
    # R = pelvis^T foot Rx(-roll) Ry(-pitch-knee)
    cr, sr = math.cos(-ankle_roll), math.sin(-ankle_roll)
    cp, sp = math.cos(-ankle_pitch - knee), math.sin(-ankle_pitch - knee)
    rx_m = np.array(((1.0, 0.0, 0.0), (0.0, cr, -sr), (0.0, sr, cr)))
    ry_m = np.array(((cp, 0.0, sp), (0.0, 1.0, 0.0), (-sp, 0.0, cp)))
    rot = pelvis_rot.T @ foot_rot @ rx_m @ ry_m
    hip_yaw = math.atan2(-rot[0, 1], rot[1, 1])
    cz, sz = math.cos(hip_yaw), math.sin(hip_yaw)
    hip_roll = math.atan2(rot[2, 1], -rot[0, 1] * sz + rot[1, 1] * cz)
    hip_pitch = math.atan2(-rot[2, 0], rot[2, 2])
    out[0], out[1], out[2], out[3], out[4], out[5] = hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll
    return out
