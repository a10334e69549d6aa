"""battery-removal-v0: lift a battery out of an open receptacle (a non-Meta-World task, registered from outside `envs`).

Modelled on the seed paper's case study (removing a battery from a device): a battery (a 4 x 2 x 1.5 cm box,
its long side along x, so the fingers, which close along y, grip its 2 cm width) rests on the table inside
a receptacle open at the top, four thin walls with their rim 4 cm above the table. The task vector is the
receptacle's xy and the height to lift the battery to: (x, y, z), metres, z above the table. The
battery starts at the receptacle's centre; the goal is the point (x, y, z), straight above it.

The whole task is this module: its scene (MJCF bodies and explicit contact pairs for `envs.scene`), where
the task vector puts things (`layout`), what the policy observes (`object_pose`), the reward, and
`@envs.register`. Importing it registers the family, after which `envs.make("battery-removal-v0")`,
`envs.sample_tasks(...)` and `envs.task_sets.get("ML1:battery-removal-v0", seed)` (Meta-World-style
seeded task vectors) serve it like a built-in one; `python -m mjx_maml.train --imports
examples.battery_removal --task-set ML1:battery-removal-v0` trains on it.

Contacts (explicit pairs, few to keep MJX's compile small): the battery against the table, the two fingers
and the four walls. The fingers have no pairs with the walls (the receptacle is wide enough that an
open gripper straddling the battery clears them; a hand driven into a wall passes through it).

Reward (Meta-World's pick-place shape, in [0, 10]): the caging-and-gripping term of pick-place
(`rewards.gripper_caging_pick`) Hamacher-multiplied with an in-place term (a long-tail tolerance of the
battery's distance to the goal), plus 1 + 5 in-place while the battery is held off the table; 10 on
success. Success: the battery's underside at least `LIFT_MARGIN` above the rim while held (the
tool-centre point within `HOLD_RADIUS` of the battery's centre), i.e. out of the receptacle; it does
not depend on z, which shapes the reward only (every goal lies above the height that counts).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

import envs
from envs import rewards, scene
from envs.sawyer import SawyerEnv

BATTERY_HALF = (0.02, 0.01, 0.0075)  # m: 4 x 2 x 1.5 cm
BATTERY_MASS = 0.03  # kg (a density of 2.5 g/cm^3)
WALL_HALF_THICKNESS = 0.0025
INNER_HALF = (0.04, 0.06)  # m: the receptacle's inside, x and y half-widths (clears the open fingers)
RIM_Z = 0.04  # m: top of the walls above the table
LIFT_MARGIN = 0.02  # m: success needs the battery's underside this far above the rim
HOLD_RADIUS = 0.02  # m: ... and the tool-centre point this close to its centre (held, not tossed)
GOAL_RADIUS = 0.02  # m: in-place term is 1 within this distance of the goal

_COLLIDE = scene.object_contact()  # Meta-World's object contact parameters; collides through explicit pairs only


def _box_inertia(mass: float, half: tuple[float, float, float]) -> str:
    """A solid box's principal moments (kg m^2), as MJCF `diaginertia`."""
    x, y, z = (2 * h for h in half)
    return " ".join(f"{mass / 12 * (b * b + c * c):.6g}" for b, c in ((y, z), (x, z), (x, y)))


def _walls() -> str:
    """The receptacle's four walls (names wall_xneg, wall_xpos, wall_yneg, wall_ypos), rim at RIM_Z."""
    t, (ix, iy), hz = WALL_HALF_THICKNESS, INNER_HALF, RIM_Z / 2
    walls = {
        "wall_xneg": ((-ix - t, 0.0), (t, iy + 2 * t)),
        "wall_xpos": ((ix + t, 0.0), (t, iy + 2 * t)),
        "wall_yneg": ((0.0, -iy - t), (ix, t)),
        "wall_ypos": ((0.0, iy + t), (ix, t)),
    }
    return "".join(
        f'<geom name="{name}" type="box" pos="{x} {y} {hz}" size="{sx} {sy} {hz}" rgba=".35 .35 .4 1" {_COLLIDE}/>'
        for name, ((x, y), (sx, sy)) in walls.items()
    )


WALL_GEOMS = ("wall_xneg", "wall_xpos", "wall_yneg", "wall_ypos")
BODIES = f"""
    <body name="receptacle" pos="0 0.65 0">{_walls()}</body>
    <body name="battery" pos="0 0.65 {BATTERY_HALF[2]}">
      <freejoint name="battery_joint"/>
      <inertial pos="0 0 0" mass="{BATTERY_MASS}" diaginertia="{_box_inertia(BATTERY_MASS, BATTERY_HALF)}"/>
      <geom name="battery_geom" type="box" size="{' '.join(map(str, BATTERY_HALF))}" rgba=".1 .4 .8 1" {_COLLIDE}/>
    </body>
"""


@envs.register
class BatteryRemovalV0(SawyerEnv):
    name = "battery-removal-v0"
    # Task vector: receptacle x, y and the goal's height above the table (m).
    rand_low = (-0.1, 0.6, 0.1)
    rand_high = (0.1, 0.7, 0.2)
    goal_low = (-0.1, 0.6, 0.1)  # the goal (x, y, z): straight above the battery's start
    goal_high = (0.1, 0.7, 0.2)

    def scene_spec(self) -> scene.SceneSpec:
        pairs = (("table_top", "battery_geom"),) + scene.finger_pairs("battery_geom")
        pairs += tuple(("battery_geom", wall) for wall in WALL_GEOMS)
        return scene.SceneSpec(name=self.name, bodies=BODIES, pairs=pairs)

    def layout(self, rand_vec: jax.Array, settled_qpos: jax.Array):
        receptacle = jnp.array([rand_vec[0], rand_vec[1], 0.0])
        battery = self.qpos_address("battery_joint")
        # The battery keeps the height and orientation it settled to (on the table, inside the walls).
        obj_init = jnp.array([rand_vec[0], rand_vec[1], settled_qpos[battery + 2]])
        qpos = settled_qpos.at[battery : battery + 3].set(obj_init)
        episode = {"target_pos": jnp.array([rand_vec[0], rand_vec[1], rand_vec[2]]), "obj_init_pos": obj_init}
        return qpos, {"receptacle": receptacle}, episode

    def object_pose(self, data):
        return self.body_and_geom_pose(data, "battery", "battery_geom")

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        obj_to_target = jnp.linalg.norm(obj - target)
        in_place = rewards.tolerance(obj_to_target, (0.0, GOAL_RADIUS), jnp.linalg.norm(obj_init - target))
        grasp = rewards.gripper_caging_pick(action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"])
        tcp_to_obj = jnp.linalg.norm(obj - tcp)
        held = tcp_to_obj < HOLD_RADIUS
        lifted = held & (obs[3] > 0) & (obj[2] - 0.01 > obj_init[2])
        reward = rewards.hamacher_product(grasp, in_place)
        reward = jnp.where(lifted, reward + 1.0 + 5.0 * in_place, reward)
        out = held & (obj[2] - BATTERY_HALF[2] >= RIM_Z + LIFT_MARGIN)
        return jnp.where(out, 10.0, reward), out.astype(jnp.float32)
