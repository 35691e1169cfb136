"""URDFs for the import-urdf tests, written here from published geometry (kinematics only:
joints' origins, axes and limits; no meshes or inertia), and the chain they describe,
computed with numpy from the URDF's own transforms."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

#: The SO-101 arm: the joint origins, axes and limits of TheRobotStudio's
#: so101_new_calib.urdf (SO-ARM100 repository, Simulation/SO101), with its tool frame.
SO101_JOINTS = [
    # name, type, parent, child, xyz, rpy, axis, (lower, upper)
    ("shoulder_pan", "revolute", "base", "shoulder", "0.0207909 -0.0230745 0.0948817",
     "-3.14159 6.03684e-16 1.5708", "0 0 1", (-1.91986, 1.91986)),
    ("shoulder_lift", "revolute", "shoulder", "upper_arm", "-0.0303992 -0.0182778 -0.0542",
     "-1.5708 -1.5708 0", "0 0 1", (-1.74533, 1.74533)),
    ("elbow_flex", "revolute", "upper_arm", "lower_arm", "-0.11257 -0.028 2.46331e-16",
     "-1.22818e-15 5.75928e-16 1.5708", "0 0 1", (-1.69, 1.69)),
    ("wrist_flex", "revolute", "lower_arm", "wrist", "-0.1349 0.0052 1.65232e-16",
     "3.2474e-15 2.86219e-15 -1.5708", "0 0 1", (-1.65806, 1.65806)),
    ("wrist_roll", "revolute", "wrist", "gripper", "0 -0.0611 0.0181",
     "1.5708 -9.38083e-08 3.14159", "0 0 1", (-2.74385, 2.84121)),
    ("gripperframe_frame", "fixed", "gripper", "gripperframe",
     "-0.0079 -0.000218121 -0.0981274", "1.5708 1.22465e-16 1.5708", "0 0 0", None),
    ("gripper", "revolute", "gripper", "moving_jaw_so101_v1", "0.0202 0.0188 -0.0234",
     "1.5708 -5.14108e-17 -1.38655e-14", "0 0 1", (-0.174533, 1.74533)),
    ("baseframe_frame", "fixed", "base", "baseframe", "0.020791 0.0157608 0.0324817",
     "0 0 0", "0 0 0", None),
]  # fmt: skip

#: The PincherX 100: Interbotix's px100.urdf.xacro (interbotix_ros_manipulators,
#: interbotix_xsarm_descriptions) expanded with the gripper, its bar and fingers.
PX100_JOINTS = [
    ("waist", "revolute", "base_link", "shoulder_link", "0 0 0.05085", "0 0 0", "0 0 1",
     (-math.pi + 1e-5, math.pi - 1e-5)),
    ("shoulder", "revolute", "shoulder_link", "upper_arm_link", "0 0 0.04225", "0 0 0", "0 1 0",
     (math.radians(-111), math.radians(107))),
    ("elbow", "revolute", "upper_arm_link", "forearm_link", "0.035 0 0.1", "0 0 0", "0 1 0",
     (math.radians(-121), math.radians(92))),
    ("wrist_angle", "revolute", "forearm_link", "gripper_link", "0.1 0 0", "0 0 0", "0 1 0",
     (math.radians(-100), math.radians(123))),
    ("ee_arm", "fixed", "gripper_link", "ee_arm_link", "0.063 0 0", "0 0 0", "1 0 0", None),
    ("gripper", "continuous", "ee_arm_link", "gripper_prop_link", "0.0055 0 0", "0 0 0",
     "1 0 0", None),
    ("gripper_bar", "fixed", "ee_arm_link", "gripper_bar_link", "0 0 0", "0 0 0", "1 0 0", None),
    ("ee_bar", "fixed", "gripper_bar_link", "fingers_link", "0.023 0 0", "0 0 0", "1 0 0", None),
    ("left_finger", "prismatic", "fingers_link", "left_finger_link", "0 0 0", "0 0 0", "0 1 0",
     (0.015, 0.037)),
    ("ee_gripper", "fixed", "fingers_link", "ee_gripper_link", "0.027575 0 0", "0 0 0", "1 0 0",
     None),
]  # fmt: skip

#: Not cylindrical: a SCARA-like arm whose second joint is vertical like its first.
SCARA_JOINTS = [
    ("j1", "revolute", "base", "l1", "0 0 0.1", "0 0 0", "0 0 1", (-2.0, 2.0)),
    ("j2", "revolute", "l1", "l2", "0.2 0 0", "0 0 0", "0 0 1", (-2.0, 2.0)),
    ("j3", "revolute", "l2", "l3", "0.15 0 0", "0 0 0", "0 1 0", (-2.0, 2.0)),
    ("tool", "fixed", "l3", "tool0", "0.05 0 0", "0 0 0", "0 0 0", None),
]  # fmt: skip


def urdf_text(name: str, joints: list) -> str:
    links = []
    for j in joints:
        for link in (j[2], j[3]):
            if link not in links:
                links.append(link)
    out = [f'<?xml version="1.0"?>\n<robot name="{name}">']
    out += [f'  <link name="{link}"/>' for link in links]
    for n, kind, parent, child, xyz, rpy, axis, limits in joints:
        out.append(f'  <joint name="{n}" type="{kind}">')
        out.append(f'    <origin xyz="{xyz}" rpy="{rpy}"/>')
        out.append(f'    <parent link="{parent}"/>\n    <child link="{child}"/>')
        out.append(f'    <axis xyz="{axis}"/>')
        if limits:
            out.append(
                f'    <limit effort="10" velocity="10" lower="{limits[0]}" upper="{limits[1]}"/>'
            )
        out.append("  </joint>")
    out.append("</robot>\n")
    return "\n".join(out)


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _axis_angle(axis: np.ndarray, q: float) -> np.ndarray:
    """Rodrigues' rotation about a unit axis."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(q) * k + (1 - math.cos(q)) * (k @ k)


def chain_frames(text: str, tip: str, q: dict[str, float]) -> dict[str, np.ndarray]:
    """Each joint's frame (4×4, in the root link) on the chain to ``tip``, and the tip's,
    at joint angles ``q`` (rad, 0 for joints not given): the URDF's transforms composed."""
    root = ET.fromstring(text)
    by_child = {e.find("child").get("link"): e for e in root.findall("joint")}  # type: ignore[union-attr]
    chain = []
    link = tip
    while link in by_child:
        chain.append(by_child[link])
        link = by_child[link].find("parent").get("link")  # type: ignore[union-attr]
    frames = {}
    m = np.eye(4)
    for e in reversed(chain):
        o = e.find("origin")
        t = np.eye(4)
        t[:3, :3] = _rpy(*(float(v) for v in o.get("rpy").split()))  # type: ignore[union-attr]
        t[:3, 3] = [float(v) for v in o.get("xyz").split()]  # type: ignore[union-attr]
        m = m @ t
        frames[e.get("name")] = m.copy()
        if e.get("type") in ("revolute", "continuous"):
            axis = np.array([float(v) for v in e.find("axis").get("xyz").split()])  # type: ignore[union-attr]
            r = np.eye(4)
            r[:3, :3] = _axis_angle(axis / np.linalg.norm(axis), q.get(e.get("name"), 0.0))
            m = m @ r
    frames[tip] = m
    return frames
