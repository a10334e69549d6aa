"""Builds the MJX scene of a task: Meta-World's Sawyer, the table, the mocap weld and the task's objects.

The scene follows docs/metaworld.md §1 with three changes made for MJX speed, each kept within the measured
behaviour of Meta-World:
- Collision uses primitives only and explicit `<contact><pair>`s: only geoms that must touch may
  collide (gripper claws/pads against the table and the task's objects, objects against the table).
  Pair parameters are mixed from the two geoms exactly as MuJoCo mixes them for a geom-geom contact
  (max friction, solmix-averaged solref/solimp); every pair uses condim 3 and margin 0 (MJX's
  convex collisions implement no margin; Meta-World's pads have a 1 mm margin).
- Pyramidal friction cone and a Newton solver with few iterations (elliptic cones raise in MJX under
  jax 0.10 when no contact is active). Exception: the cylinder families (reach, push, pick-place) use
  Meta-World's elliptic cone and condim 4 (`SceneSpec.cone`/`condim`; their cylinder always touches the
  table): with pyramidal rows and the pads' friction 2 the fingers squeeze ~5 mm deeper into the puck
  (claw gap 3.5 cm, Meta-World 4.3-4.6) and hold it where Meta-World's slips out (benchmarks/RESULTS.md §13).
- The arm links carry Meta-World's exact inertials but no geoms (they never collide in Meta-World).
Euler integration keeps `eulerdamp` on, as Meta-World does: the arm's joint damping (10) on its light
wrist links is unstable with explicit damping (measured: the settle diverges with eulerdamp off), and
the implicit damping costs one extra 9x9 factorisation per substep. Newton needs >= 2 iterations for
the weld (1 iteration leaves the arm at qpos0).
Task fixtures that Meta-World moves by editing `model.body_pos` (drawer, handle box, ...) are moved
the same way here: each env carries its own `body_pos`, so one compiled model serves a whole batch of
task variants. (Mocap fixtures would be cheaper but MJX does not move a mocap body's children.)
The scene has Meta-World's cameras (`CAMERAS`, for `envs.render`); they do not touch the physics.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import re
from collections.abc import Sequence

import mujoco
import numpy as np

ASSETS = os.path.join(os.path.dirname(__file__), "assets")

TIMESTEP = 0.0025  # s, Meta-World's physics step
FRAME_SKIP = 5  # physics steps per env step
SOLVER_ITERATIONS = 4
LINESEARCH_ITERATIONS = 8

# Meta-World's table top (z = 0) and the holed table of sweep-into (surface z = 0.05).
TABLE_TOP_Z = {"basic": 0.0, "hole": 0.05}
# The colliding gripper geoms, in the order used for pairs.
FINGER_GEOMS = ("right_finger", "left_finger")  # each the union of a claw box and its pad box

# MJCF attributes of a geom that never collides (visual only: no pair names it).
VISUAL = 'contype="0" conaffinity="0"'


def object_contact(friction: str = "1 0.005 0.0001") -> str:
    """MJCF attributes of a colliding task geom: Meta-World's object collision classes.

    Meta-World gives each object's collision geoms a class of its own (`dl_col` of the door and lock,
    `hdlprs_col`, `cm_col`, `faucet_col`, `dial_col`, `asmbly_col`, `plug_col`, `hmr_col`, `top_col`,
    `box_col`/`bin_col`, `wall_col`, `therm_col`, `obj_col`, ...); all of them have solref (0.01, 1) and
    solimp (0.99, 0.99, 0.01), and MuJoCo's default friction unless the object sets its own. Their condim is
    not set here: the pairs carry it (`SceneSpec.condim`). contype = conaffinity = 0, because geoms collide
    only through the scene's explicit pairs (module docstring), which mix these parameters (`build_model`).
    Per-geom attributes (name, rgba, ...) go beside the result.

    Args:
      friction: sliding, torsional and rolling friction (default MuJoCo's and Meta-World's 1/0.005/0.0001;
        e.g. the cube and cylinders have 1/0.1/0.002).
    """
    return f'friction="{friction}" solref="0.01 1" solimp="0.99 0.99 0.01" contype="0" conaffinity="0"'

_TABLE_GEOM = (
    'friction="1 0.005 0.0001" solref="0.02 1" solimp="0.9 0.95 0.001" contype="0" conaffinity="0"'
)
_BASIC_TABLE = f"""
    <geom name="table_top" type="plane" pos="0 0.6 0" size="0.7 0.4 0.05" rgba=".6 .6 .5 1" {_TABLE_GEOM}/>
"""
# sweep-into's table: a 5 cm slab (surface z = 0.05) with a 16 x 16 cm hole centred at (0, 0.84), above
# the table box whose top (z = 0) is the floor of the hole. The fingers collide with the plane
# `table_top` (the slab surface, hole ignored); the cube collides with the slab pieces and the hole floor.
_HOLE_TABLE = f"""
    <geom name="table_top" type="plane" pos="0 0.6 0.05" size="0.7 0.4 0.05" rgba="0 0 0 0" {_TABLE_GEOM}/>
    <geom name="hole_floor" type="plane" pos="0 0.84 0" size="0.08 0.08 0.05" rgba=".3 .3 .3 1" {_TABLE_GEOM}/>
    <geom name="slab_front" type="box" pos="0 0.48 0" size="0.08 0.28 0.05" rgba=".6 .6 .5 1" {_TABLE_GEOM}/>
    <geom name="slab_left" type="box" pos="-0.39 0.6 0" size="0.31 0.4 0.05" rgba=".6 .6 .5 1" {_TABLE_GEOM}/>
    <geom name="slab_right" type="box" pos="0.39 0.6 0" size="0.31 0.4 0.05" rgba=".6 .6 .5 1" {_TABLE_GEOM}/>
    <geom name="slab_back" type="box" pos="0 0.96 0" size="0.08 0.04 0.05" rgba=".6 .6 .5 1" {_TABLE_GEOM}/>
"""
# Retaining walls (visual: the arm cannot reach them inside the mocap bounds).
_WALLS = """
    <geom type="box" pos="0 0.21 0.06" size="0.7 0.01 0.06" rgba=".5 .5 .5 .3" contype="0" conaffinity="0"/>
    <geom type="box" pos="0 0.99 0.06" size="0.7 0.01 0.06" rgba=".5 .5 .5 .3" contype="0" conaffinity="0"/>
    <geom type="box" pos="-0.69 0.6 0.06" size="0.01 0.38 0.06" rgba=".5 .5 .5 .3" contype="0" conaffinity="0"/>
    <geom type="box" pos="0.69 0.6 0.06" size="0.01 0.38 0.06" rgba=".5 .5 .5 .3" contype="0" conaffinity="0"/>
"""

# Meta-World v3's cameras (metaworld/assets/objects/assets/xyz_base.xml), with its poses: four fixed in
# the world and two that ride on the hand. (Meta-World compiles with angle="radian", as this scene does.)
_WORLD_CAMERAS = """
    <camera name="topview" pos="0 0.5 1.5"/>
    <camera name="corner" mode="fixed" pos="-1.1 -0.4 0.6" xyaxes="-1 1 0 -0.2 -0.2 -1"/>
    <camera name="corner2" fovy="60" mode="fixed" pos="1.3 -0.2 1.1" euler="3.9 2.3 0.6"/>
    <camera name="corner3" fovy="45" mode="fixed" pos="0.9 0 1.5" euler="3.5 2.7 1"/>
"""
_HAND_CAMERAS = """
    <camera name="behindGripper" mode="track" pos="0 0 -0.5" quat="0 1 0 0" fovy="60"/>
    <camera name="gripperPOV" mode="track" pos="0.04 -0.06 0" quat="-1 -1.3 0 0" fovy="90"/>
"""
CAMERAS: tuple[str, ...] = ("topview", "corner", "corner2", "corner3", "behindGripper", "gripperPOV")  # ids 0..5, as Meta-World's


@dataclasses.dataclass(frozen=True)
class SceneSpec:
    """What a task adds to the shared scene.

    Attributes:
      name: model name (the task name).
      bodies: MJCF of the task's world bodies; fixtures that a task variant moves are `mocap="true"`.
      pairs: (geom1, geom2) names that may touch, or (geom1, geom2, condim) to override `condim` for that pair;
        geoms must have contype/conaffinity 0.
      table: "basic" (surface z = 0) or "hole" (sweep-into's table, surface z = 0.05).
      assets: MJCF `<asset>` children (meshes).
      cone: the friction cone, "pyramidal" (default, cheaper) or "elliptic" (Meta-World's).
      condim: the condim of every pair (3 by default; Meta-World's fingers and most objects have 4).
    """

    name: str
    bodies: str
    pairs: tuple[tuple[str, str] | tuple[str, str, int], ...]
    table: str = "basic"
    assets: str = ""
    cone: str = "pyramidal"
    condim: int = 3


def finger_pairs(*geoms: str) -> tuple[tuple[str, str], ...]:
    """Pairs every colliding gripper geom with each of `geoms`."""
    return tuple((finger, geom) for geom in geoms for finger in FINGER_GEOMS)


def _robot_xml() -> str:
    """The robot's body tree (envs/assets/sawyer.xml), with Meta-World's hand cameras on its `hand` body."""
    with open(os.path.join(ASSETS, "sawyer.xml")) as f:
        text = f.read()
    robot = re.search(r"<worldbody>(.*)</worldbody>", text, re.DOTALL).group(1)
    robot, found = re.subn(r'(<body name="hand"[^>]*>)', lambda m: m.group(1) + _HAND_CAMERAS, robot, count=1)
    if not found:
        raise ValueError(f"{ASSETS}/sawyer.xml has no body named 'hand' for the hand cameras")
    return robot


def _scene_xml(spec: SceneSpec, contact: str) -> str:
    table = {"basic": _BASIC_TABLE, "hole": _HOLE_TABLE}[spec.table]
    return f"""
<mujoco model="{spec.name}">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{TIMESTEP}" integrator="Euler" solver="Newton" cone="{spec.cone}" jacobian="dense"
          iterations="{SOLVER_ITERATIONS}" ls_iterations="{LINESEARCH_ITERATIONS}"/>
  <asset>{spec.assets}</asset>
  <worldbody>
    <light directional="true" pos="0 0 2" dir="0 0 -1"/>
    {_WORLD_CAMERAS}
    {table}
    {_WALLS}
    {_robot_xml()}
    <body name="mocap" mocap="true" pos="0 0 0"/>
    {spec.bodies}
  </worldbody>
  <contact>{contact}</contact>
  <actuator>
    <position name="r_close" joint="r_close" kp="400" ctrlrange="-1 1"/>
    <position name="l_close" joint="l_close" kp="400" ctrlrange="-1 1"/>
  </actuator>
  <equality>
    <weld name="mocap_weld" body1="mocap" body2="hand" solref="0.02 1" anchor="0 0 0"
          relpose="0 0 0 1 0 0 0" torquescale="5"/>
  </equality>
</mujoco>"""


def _mixed_pair(model: mujoco.MjModel, name1: str, name2: str, condim: int = 3) -> str:
    """A `<pair>` whose friction/solref/solimp equal MuJoCo's mixing of the two geoms' own parameters."""
    g1, g2 = model.geom(name1), model.geom(name2)
    mix = g1.solmix[0] / (g1.solmix[0] + g2.solmix[0])
    friction = np.maximum(g1.friction, g2.friction)
    friction5 = (friction[0], friction[0], friction[1], friction[2], friction[2])
    solref = mix * g1.solref + (1 - mix) * g2.solref
    solimp = mix * g1.solimp + (1 - mix) * g2.solimp

    def fmt(v):
        return " ".join(f"{float(x):.6g}" for x in np.ravel(v))

    return (
        f'<pair geom1="{name1}" geom2="{name2}" condim="{condim}" friction="{fmt(friction5)}" '
        f'solref="{fmt(solref)}" solimp="{fmt(solimp)}" margin="0"/>'
    )


@functools.cache
def build_model(spec: SceneSpec) -> mujoco.MjModel:
    """Compiles the task scene (cached per spec). The model is MJX-ready (`mjx.put_model`)."""
    bare = mujoco.MjModel.from_xml_string(_scene_xml(spec, ""))
    for name in {n for pair in spec.pairs for n in pair[:2]}:
        geom = bare.geom(name)
        if geom.contype[0] or geom.conaffinity[0]:
            raise ValueError(f"geom {name!r} of {spec.name} must have contype=conaffinity=0 (pairs only)")
    contact = "".join(_mixed_pair(bare, pair[0], pair[1], pair[2] if len(pair) > 2 else spec.condim) for pair in spec.pairs)
    return mujoco.MjModel.from_xml_string(_scene_xml(spec, contact))


# A scene holding several families' bodies (envs/union.py) prefixes each family's names with this.
FAMILY_PREFIX = re.compile(r"^f\d+_")


def family_prefix(index: int) -> str:
    """The name prefix of the `index`-th family of a union scene ("f0_", "f1_", ...)."""
    return f"f{index}_"


def local_name(name: str, prefix: str) -> str | None:
    """A scene name as family `prefix` calls it: without the prefix if it has it, unchanged if it has no
    family prefix (the robot's, the table's), None if it is another family's."""
    if prefix and name.startswith(prefix):
        return name[len(prefix):]
    return None if FAMILY_PREFIX.match(name) else name


class FamilyModel:
    """A compiled scene seen through one family's names: `body`, `geom`, `site` and `joint` look `prefix +
    name` up first, then `name` (the robot's and the table's, which no family prefixes); every other
    attribute is the `mujoco.MjModel`'s. Lets a task's code, which names its own bodies, run unchanged
    on a scene that holds other families' bodies too (envs/union.py). Task code that runs MuJoCo on the
    host passes `compiled(model)` to it and finds ids through the FamilyModel, not through `MjData`'s names."""

    def __init__(self, model: mujoco.MjModel, prefix: str) -> None:
        self._model, self.prefix = model, prefix

    @property
    def compiled(self) -> mujoco.MjModel:
        """The `mujoco.MjModel` itself (for `mujoco.MjData`, `mujoco.mj_kinematics`, ...)."""
        return self._model

    def __getattr__(self, attr: str):
        return getattr(self._model, attr)

    def _find(self, kind: mujoco.mjtObj, accessor: str, name):
        if isinstance(name, str) and mujoco.mj_name2id(self._model, kind, self.prefix + name) >= 0:
            name = self.prefix + name
        return getattr(self._model, accessor)(name)

    def body(self, name):
        return self._find(mujoco.mjtObj.mjOBJ_BODY, "body", name)

    def geom(self, name):
        return self._find(mujoco.mjtObj.mjOBJ_GEOM, "geom", name)

    def site(self, name):
        return self._find(mujoco.mjtObj.mjOBJ_SITE, "site", name)

    def joint(self, name):
        return self._find(mujoco.mjtObj.mjOBJ_JOINT, "joint", name)


def compiled(model: mujoco.MjModel | FamilyModel) -> mujoco.MjModel:
    """The `mujoco.MjModel` of a task's `mj_model` (a `FamilyModel` in a union scene)."""
    return model.compiled if isinstance(model, FamilyModel) else model


MOCAP_QUAT = np.array([1.0, 0.0, 1.0, 0.0]) / np.sqrt(2.0)  # Meta-World forces (1, 0, 1, 0), normalised
SETTLE_STEPS = 50  # `_reset_hand`: 50 x frame_skip substeps with the mocap at hand_init_pos


@dataclasses.dataclass(frozen=True)
class SettledState:
    """The robot and objects after Meta-World's reset settle (docs/metaworld.md §1.6), from qpos0.

    Attributes are numpy arrays: qpos (nq,), qvel (nv,), tcp (3,), left_pad/right_pad (3,) pad body
    positions, hand (3,) hand body position.
    """

    qpos: np.ndarray
    qvel: np.ndarray
    tcp: np.ndarray
    left_pad: np.ndarray
    right_pad: np.ndarray
    hand: np.ndarray


def settle(model: mujoco.MjModel, hand_init_pos: Sequence[float], steps: int = SETTLE_STEPS) -> SettledState:
    """Runs `_reset_hand` from qpos0 with MuJoCo (C) on the same model MJX uses.

    Meta-World settles the arm for 50 steps (gripper open) on every reset, starting from qpos0. The
    result depends only on `hand_init_pos` (the arm touches no task object while it swings in; in
    Meta-World's handle tasks a claw brushes the handle, changing the arm's pose by < 0.3 mm), so it is
    computed once per task family on the host and reused by every MJX reset (which then costs no physics).
    Free objects settle from their MJCF poses at the same time (giving e.g. push's rest height).

    Args:
      model: the task's compiled scene (fixtures at their MJCF default positions).
      hand_init_pos: (3,) mocap target of the settle, metres.
      steps: env steps of the settle (Meta-World's SETTLE_STEPS; box-close steps once more after it).
    """
    data = mujoco.MjData(model)
    mocap = model.body("mocap").mocapid[0]
    for _ in range(steps):
        data.mocap_pos[mocap] = hand_init_pos
        data.mocap_quat[mocap] = MOCAP_QUAT
        data.ctrl[:] = (-1.0, 1.0)
        mujoco.mj_step(model, data, nstep=FRAME_SKIP)
    mujoco.mj_forward(model, data)
    tcp = (data.site("rightEndEffector").xpos + data.site("leftEndEffector").xpos) / 2
    return SettledState(
        qpos=data.qpos.copy(),
        qvel=data.qvel.copy(),
        tcp=tcp.copy(),
        left_pad=data.body("leftpad").xpos.copy(),
        right_pad=data.body("rightpad").xpos.copy(),
        hand=data.body("hand").xpos.copy(),
    )


def cylinder_mesh_asset(name: str, radius: float, half_height: float, sides: int = 16) -> str:
    """A `<mesh>` prism circumscribing a z-axis cylinder, for contacts MJX lacks (box-cylinder).

    The polygon's vertices lie on the cylinder's circle; its flat sides are at most
    radius * (1 - cos(pi / sides)) inside it (0.4 mm for r = 2 cm, 16 sides).
    """
    angles = 2 * np.pi * np.arange(sides) / sides
    ring = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)
    vertices = [(x, y, z) for z in (-half_height, half_height) for x, y in ring]
    text = " ".join(f"{v:.6g}" for vertex in vertices for v in vertex)
    return f'<mesh name="{name}" vertex="{text}"/>'
