"""Writes `envs/assets/sawyer.xml`: Meta-World's Sawyer arm and gripper as an MJX-friendly MJCF body tree.

Run once in the reference venv (metaworld==3.1.1 + mujoco==3.3.0, see record_metaworld_reference.py):

    /path/to/ref-venv/bin/python scripts/extract_sawyer.py

The script compiles Meta-World's own `sawyer_push_v3.xml` and copies, from the compiled model, every
dynamic quantity of the robot: body frames, inertials (mass, centre, principal inertia and frame), joint
axes, ranges, damping and armature, and the gripper's claw+pad boxes (merged into one box per finger) and end-effector sites. Meshes are
dropped (the arm links never collide in Meta-World, docs/metaworld.md §1.2), bodies that carry no mass and no
joint are dropped, and the `right_hand` collision mesh is replaced by its bounding box. The result is
the robot only; `envs/scene.py` adds the table, walls, mocap weld, actuators and task objects.
"""

import os

import metaworld
import mujoco
import numpy as np

PAD_GEOMS = {"rightclaw": "rightpad_geom", "leftclaw": "leftpad_geom"}  # claw body -> its pad's geom
SITES = ("rightEndEffector", "leftEndEffector", "endEffector")


def fmt(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.asarray(values).ravel())


def rotate(quat, vec):
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vec, float), np.asarray(quat, float))
    return out


def main() -> None:
    path = os.path.join(os.path.dirname(metaworld.__file__), "assets/sawyer_xyz/sawyer_push_v3.xml")
    model = mujoco.MjModel.from_xml_path(path)
    root = model.body("right_arm_base_link").id
    children: dict[int, list[int]] = {}
    for b in range(model.nbody):
        children.setdefault(int(model.body_parentid[b]), []).append(b)

    def keep(b: int) -> bool:
        name = model.body(b).name
        has_joint = model.body_jntnum[b] > 0
        heavy = model.body_mass[b] > 1e-3  # drops the 0.1 g placeholder bodies
        subtree_keep = any(keep(c) for c in children.get(b, []))
        return has_joint or heavy or subtree_keep or name in ("hand", "right_hand", "rightpad", "leftpad")

    lines: list[str] = []

    def emit(b: int, depth: int) -> None:
        pad = "  " * depth
        name = model.body(b).name
        lines.append(f'{pad}<body name="{name}" pos="{fmt(model.body_pos[b])}" quat="{fmt(model.body_quat[b])}">')
        if model.body_mass[b] > 0:
            lines.append(
                f'{pad}  <inertial pos="{fmt(model.body_ipos[b])}" quat="{fmt(model.body_iquat[b])}" '
                f'mass="{model.body_mass[b]:.9g}" diaginertia="{fmt(model.body_inertia[b])}"/>'
            )
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            dof = model.jnt_dofadr[j]
            kind = {mujoco.mjtJoint.mjJNT_HINGE: "hinge", mujoco.mjtJoint.mjJNT_SLIDE: "slide"}[model.jnt_type[j]]
            lines.append(
                f'{pad}  <joint name="{model.joint(j).name}" type="{kind}" axis="{fmt(model.jnt_axis[j])}" '
                f'limited="true" range="{fmt(model.jnt_range[j])}" damping="{model.dof_damping[dof]:.9g}" '
                f'armature="{model.dof_armature[dof]:.9g}"/>'
            )
        if name in PAD_GEOMS:
            # The claw box and its pad box have equal x/z extents and overlap in y: one box, their exact
            # union, collides for both, with the pad's contact parameters (the gripping surface).
            claw, pad_geom = model.geom(model.body_geomadr[b]), model.geom(PAD_GEOMS[name])
            pad_offset = model.body_pos[model.geom_bodyid[pad_geom.id]]
            lo = np.minimum(claw.pos - claw.size, pad_offset + pad_geom.pos - pad_geom.size)
            hi = np.maximum(claw.pos + claw.size, pad_offset + pad_geom.pos + pad_geom.size)
            lines.append(
                f'{pad}  <geom name="{name.replace("claw", "_finger")}" type="box" size="{fmt((hi - lo) / 2)}" '
                f'pos="{fmt((hi + lo) / 2)}" friction="{fmt(pad_geom.friction)}" solref="{fmt(pad_geom.solref)}" '
                f'solimp="{fmt(pad_geom.solimp[:3])}" contype="0" conaffinity="0" rgba="0.8 0.8 0.8 1"/>'
            )
        for g in range(model.body_geomadr[b], model.body_geomadr[b] + model.body_geomnum[b]):
            if model.geom_contype[g] == 1 and name == "right_hand":
                # Collision mesh of the gripper base, replaced by its oriented bounding box.
                lines.append(
                    f'{pad}  <geom name="hand_box" type="box" size="{fmt(model.geom_aabb[g][3:])}" '
                    f'pos="{fmt(model.geom_pos[g] + rotate(model.geom_quat[g], model.geom_aabb[g][:3]))}" '
                    f'quat="{fmt(model.geom_quat[g])}" '
                    f'contype="0" conaffinity="0" mass="0"/>'
                )
        for s in range(model.nsite):
            if model.site_bodyid[s] == b and model.site(s).name in SITES:
                lines.append(f'{pad}  <site name="{model.site(s).name}" pos="{fmt(model.site_pos[s])}" size="0.005"/>')
        for c in children.get(b, []):
            if keep(c):
                emit(c, depth + 1)
        lines.append(f"{pad}</body>")

    emit(root, 2)
    header = (
        "<!-- Generated by scripts/extract_sawyer.py from metaworld 3.1.1 (sawyer_push_v3.xml, mujoco "
        f"{mujoco.__version__}). Do not edit by hand. -->\n<mujocoinclude>\n  <worldbody>\n"
    )
    out = os.path.join(os.path.dirname(__file__), "..", "envs", "assets", "sawyer.xml")
    with open(out, "w") as f:
        f.write(header + "\n".join(lines) + "\n  </worldbody>\n</mujocoinclude>\n")
    print("wrote", os.path.normpath(out))


if __name__ == "__main__":
    main()
