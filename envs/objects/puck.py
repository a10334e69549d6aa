"""The plate (a flat box on two horizontal slides) that the plate-slide families share (docs/metaworld.md §2.19,
docs/tasks.md for the -side/-back variants): MJCF, pairs, placement and the two reward forms."""

import jax.numpy as jnp

from envs import rewards, scene
from envs.sawyer import SawyerEnv

TARGET_RADIUS = 0.05

# `puck_channel` (static) carries the plate on slides goal_slidex (x, [-0.2, 0.2]) and goal_slidey (y, [0, 0.3]),
# damping 1, armature 0.001; the plate is a 10 x 10 x 3 cm box of 0.05 kg (Meta-World's `puck_col`: solref
# (0.01, 1), solimp (0.99, 0.99, 0.01)). It rides 1.5 cm above the table and never touches it. Measured in
# Meta-World under the scripted policies: the claws and pads touch the plate, and in plate-slide-side the
# table too (`extra_pairs`); the goal cabinet (`puck_goal`) is visual here.
_PLATE = f"""
    <body name="puck_channel" pos="0 0.6 0.015">
      <body name="puck_body">
        <inertial pos="0 0 0" mass="0.05" diaginertia="4.54167e-05 4.54167e-05 8.33333e-05"/>
        <joint name="goal_slidex" type="slide" axis="1 0 0" range="-0.2 0.2" damping="1" armature="0.001"/>
        <joint name="goal_slidey" type="slide" axis="0 1 0" range="0 0.3" damping="1" armature="0.001"/>
        <geom name="puck" type="box" size="0.05 0.05 0.015" rgba="0.15 0.15 0.15 1" {scene.object_contact()}/>
      </body>
    </body>
"""
_CABINET = '<geom type="box" pos="0 0.05 0.05" size="0.1 0.05 0.05" rgba="0.5 0.4 0.3 0.4" contype="0" conaffinity="0"/>'
PLATE_BODIES = _PLATE + f'<body name="puck_goal" pos="0 0.85 0">{_CABINET}</body>'  # sawyer_plate_slide.xml
SIDEWAY_PLATE_BODIES = _PLATE + f'<body name="puck_goal" pos="-0.3 0.6 0" euler="0 0 1.57">{_CABINET}</body>'


class PlateSlideEnv(SawyerEnv):
    """A plate-slide family: the plate starts at `start_q` (its slides), the cabinet goes where `cabinet_at` says.

    Class attributes: `sideway` (the cabinet turned, sawyer_plate_slide_sideway.xml), `start_q` (x, y slides at
    reset), `cabinet_at` ("goal": puck_goal <- the goal; "object": <- the task vector's object part; None:
    Meta-World writes the body's xpos, which has no effect, so it stays at its MJCF position), `shaped`
    (plate-slide's 8·H(reach, in place) reward; otherwise the -side/-back form 1.5·reach or 2 + 7·in place).
    """

    hand_init_pos = (0.0, 0.6, 0.2)
    sideway = False
    start_q = (0.0, 0.0)
    cabinet_at = "goal"
    shaped = False
    extra_pairs: tuple[tuple[str, str], ...] = ()

    def scene_spec(self):
        bodies = SIDEWAY_PLATE_BODIES if self.sideway else PLATE_BODIES
        return scene.SceneSpec(name=self.name, bodies=bodies, pairs=scene.finger_pairs("puck") + self.extra_pairs)

    def layout(self, rand_vec, settled_qpos):
        x, y = self.qpos_address("goal_slidex"), self.qpos_address("goal_slidey")
        qpos = settled_qpos.at[x].set(self.start_q[0]).at[y].set(self.start_q[1])
        obj_init, target = rand_vec[0:3], rand_vec[3:6]
        placed = {"goal": {"puck_goal": target}, "object": {"puck_goal": obj_init}, None: {}}[self.cabinet_at]
        return qpos, placed, {"target_pos": target, "obj_init_pos": obj_init}

    def object_pose(self, data):
        return self.body_and_geom_pose(data, "puck_body", "puck")

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        obj_to_target = jnp.linalg.norm(obj - target)
        tcp_to_obj = jnp.linalg.norm(tcp - obj)
        in_place_margin = jnp.linalg.norm(obj_init - target)
        grasp_margin = jnp.linalg.norm(episode["init_tcp"] - obj_init)
        if self.shaped:
            in_place = rewards.tolerance(obj_to_target, (0.0, TARGET_RADIUS), in_place_margin)
            grasped = rewards.tolerance(tcp_to_obj, (0.0, TARGET_RADIUS), grasp_margin)
            reward = 8.0 * rewards.hamacher_product(grasped, in_place)
        else:
            in_place = rewards.tolerance(obj_to_target, (0.0, TARGET_RADIUS), in_place_margin - TARGET_RADIUS)
            grasped = rewards.tolerance(tcp_to_obj, (0.0, TARGET_RADIUS), grasp_margin - TARGET_RADIUS)
            reward = jnp.where((tcp[2] <= 0.03) & (tcp_to_obj < 0.07), 2.0 + 7.0 * in_place, 1.5 * grasped)
        reward = jnp.where(obj_to_target < TARGET_RADIUS, 10.0, reward)
        return reward, (obj_to_target <= 0.07).astype(jnp.float32)
