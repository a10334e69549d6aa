"""The faucet that faucet-open and faucet-close share (sawyer_faucet.xml; docs/tasks.md): its MJCF, and the base
that places it, observes its handle and computes the two families' common reward.

The faucet (`faucetBase`) is a fixture placed per task (its `body_pos`). Its head turns on hinge `knob_Joint_1`
(axis z, range +-1.57, damping 2, armature 0.001) with the handle, a capsule (r 1.7 cm, half-length 5.5 cm)
pointing along -y. Meta-World's other collision geoms (base and column cylinders, the head, the handle's root)
are visual here: under both experts the claws and pads touch only the handle capsule (measured, 5 episodes each).
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.sawyer import SawyerEnv

HANDLE_LENGTH = 0.175  # Meta-World's `_handle_length`: the goal lies this far to +x (open) / -x (close), m
GOAL_HEIGHT = 0.125  # the goal's height above the faucet base, m
TARGET_RADIUS = 0.07  # Meta-World's `_target_radius`: success radius and in-place bound, m
REACH_RADIUS = 0.01  # Meta-World's `faucet_reach_radius`, m
SITE_DROP = (0.0, 0.0, -0.01)  # the observed point = the task's handle site + this
# Meta-World's elliptic cone and condim 4 (its claws and pads): with the pyramidal cone the finger pushing the
# handle is held back more at first contact and faucet-open's expert needs 64-70 steps on Meta-World's first 20
# MT1 tasks against its 56-65 (docs/tasks.md); with them 57-66.
FAUCET_CONE, FAUCET_CONDIM = "elliptic", 4

# Meta-World's `faucet_col` class: condim 3, friction 1/0.005/0.0001, solref (0.01, 1), solimp (0.99, 0.99, 0.01).
FAUCET_BODIES = f"""
    <body name="faucetBase" pos="0 0.8 0">
      <body name="faucet_link">
        <inertial pos="0 0 0.02981965" mass="0.19955397" diaginertia="0.00025341 0.00025341 0.00013814"/>
        <geom type="cylinder" pos="0 0 0.009" size="0.046 0.009" rgba="0.7 0.7 0.7 1" contype="0" conaffinity="0"/>
        <geom type="cylinder" pos="0 0 0.061" size="0.017 0.044" rgba="0.7 0.7 0.7 1" contype="0" conaffinity="0"/>
        <body name="faucet_link2" pos="0 0 0.124">
          <inertial pos="0 -0.05744999 0.001" quat="0.50003161 0.49996839 -0.49996839 0.50003161" mass="0.26813074"
                    diaginertia="1.1533695e-03 1.13758489e-03 6.82777746e-05"/>
          <joint name="knob_Joint_1" type="hinge" axis="0 0 1" range="-1.57 1.57" damping="2" armature="0.001"/>
          <geom type="cylinder" pos="0 0 0.001" size="0.032 0.02" rgba="0.7 0.7 0.7 1" contype="0" conaffinity="0"/>
          <geom type="cylinder" pos="0 -0.05 0.001" quat="0.707388 0.706825 0 0" size="0.012 0.021" rgba="0.7 0.7 0.7 1"
                contype="0" conaffinity="0"/>
          <geom name="faucet_handle" type="capsule" pos="0 -0.12 0.001" quat="0.707388 0.706825 0 0" size="0.017 0.055"
                rgba="0.5 0.1 0.1 1" {scene.object_contact()}/>
          <site name="handleStartClose" pos="0.015 -0.175 0" size="0.01"/>
          <site name="handleStartOpen" pos="-0.015 -0.175 0" size="0.005"/>
        </body>
      </body>
    </body>
"""


class FaucetEnv(SawyerEnv):
    """The faucet families: the faucet at the task vector, its handle turned towards +x (open) or -x (close).

    Subclasses set `direction` (+1: the goal at +x, -1: at -x), `observed_site` (the handle site observed, less
    1 cm in z) and `reach_offset` (added to the observed point where the reward reads the handle, m).
    """

    hand_init_pos = (0.0, 0.4, 0.2)
    mocap_low = (-0.5, 0.40, -0.15)  # Meta-World's hand_low
    goal_low = (-0.5, 0.40, -0.15)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)
    direction: float
    observed_site: str
    reach_offset: tuple[float, float, float]

    def scene_spec(self):
        pairs = scene.finger_pairs("faucet_handle")
        return scene.SceneSpec(name=self.name, bodies=FAUCET_BODIES, pairs=pairs, cone=FAUCET_CONE, condim=FAUCET_CONDIM)

    def layout(self, rand_vec, settled_qpos):
        # The handle stays at q = 0 (the settle's; Meta-World does not reset it either).
        target = rand_vec + jnp.array([self.direction * HANDLE_LENGTH, 0.0, GOAL_HEIGHT])
        return settled_qpos, {"faucetBase": rand_vec}, {"target_pos": target, "obj_init_pos": rand_vec}

    def object_pose(self, data):
        site = self.mj_model.site(self.observed_site).id
        return data.site_xpos[site] + jnp.array(SITE_DROP), data.xquat[self.mj_model.body("faucetBase").id]

    def reward(self, obs, action, live, episode):
        obj = obs[4:7] + jnp.array(self.reach_offset)
        tcp, target, obj_init = live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        target_to_obj = jnp.linalg.norm(obj - target)
        in_place_margin = jnp.abs(jnp.linalg.norm(obj_init - target) - TARGET_RADIUS)
        in_place = rewards.tolerance(target_to_obj, (0.0, TARGET_RADIUS), in_place_margin)
        reach_margin = jnp.abs(jnp.linalg.norm(obj_init - episode["init_tcp"]) - REACH_RADIUS)
        reach = rewards.tolerance(jnp.linalg.norm(obj - tcp), (0.0, REACH_RADIUS), reach_margin, sigmoid="gaussian")
        reward = 2.0 * (2.0 * reach + 3.0 * in_place)
        success = target_to_obj <= TARGET_RADIUS
        return jnp.where(success, 10.0, reward), success.astype(jnp.float32)
