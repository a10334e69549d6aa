"""The safe (docs/metaworld.md §2.4): its hinged door that door-open and door-close share, and the fixed door with
the lock lever that door-lock and door-unlock share (docs/tasks.md): MJCF, task vector, observation."""

import jax.numpy as jnp

from envs import scene
from envs.sawyer import SawyerEnv, scipy_quat_from_matrix

# The safe (`door`) is a fixture placed per task (its `body_pos`); its frame is visual (the hand stays in
# front of it). The fingers touch the handle: the post (along y) and the two coaxial grip cylinders
# (along x), as capsules of the same radius and straight length (MJX has no box-cylinder collision).
# The door panel (touched in door-close) and the handle base stay out of the fingers' reach behind the grip. Site `handle` is
# the centre and frame of Meta-World's visual handle mesh (the observed point).
# The safe's frame (its hinge-side wall `door_frame_side` carries Meta-World's `dl_col` contact parameters:
# door-close's panel meets it); the same in sawyer_door_pull.xml and sawyer_door_lock.xml.
_DL_COL = scene.object_contact()  # Meta-World's `dl_col` contact parameters
SAFE_FRAME = f"""\
      <geom name="door_frame_side" type="box" pos="-0.204 0 0" size="0.016 0.106 0.15" rgba="0.3 0.32 0.35 1" {_DL_COL}/>
      <geom type="box" pos="0.204 0 0" size="0.016 0.106 0.15" rgba="0.3 0.32 0.35 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0 0 0.138" size="0.188 0.106 0.012" rgba="0.3 0.32 0.35 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0 0 -0.138" size="0.189 0.106 0.012" rgba="0.3 0.32 0.35 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0 0.094 0" size="0.188 0.012 0.126" rgba="0.3 0.32 0.35 1" contype="0" conaffinity="0"/>
"""
DOOR_BODIES = f"""
    <body name="door" pos="0 0.9 0.15">
{SAFE_FRAME}      <body name="door_link" pos="-0.185 -0.1 0">
        <inertial pos="0.223702 -0.020428 0" quat="0.555446 0.555434 0.437591 0.437592" mass="2.22982"
                  diaginertia="0.043618 0.037338 0.01169"/>
        <joint name="doorjoint" type="hinge" axis="0 0 1" range="-2 0" damping="2" armature="0.001"/>
        <geom name="door_panel" type="box" pos="0.185 0 0" size="0.18 0.01 0.123" rgba="0.3 0.32 0.35 1" {_DL_COL}/>
        <geom type="cylinder" pos="0.325 -0.006 0" quat="0.707388 0.706825 0 0" size="0.028 0.012"
              rgba="0.75 0.75 0.75 1" contype="0" conaffinity="0"/>
        <geom name="handle_post" type="capsule" pos="0.325 -0.065 0" quat="0.707388 0.706825 0 0" size="0.013 0.047"
              rgba="0.75 0.75 0.75 1" {_DL_COL}/>
        <geom name="handle_grip" type="capsule" pos="0.381 -0.12 0" quat="0.707388 0 0.706825 0" size="0.019 0.075"
              rgba="0.75 0.75 0.75 1" {_DL_COL}/>
        <geom name="handle_knob" type="capsule" pos="0.395 -0.12 0" quat="0.707388 0 0.706825 0" size="0.023 0.054"
              rgba="0.75 0.75 0.75 1" {_DL_COL}/>
        <site name="handle" pos="0.37572163 -0.107139895 0.0000359487" quat="0.15117109 0.6907585 -0.15062097 0.69087866"
              size="0.005"/>
      </body>
    </body>
"""


class DoorEnv(SawyerEnv):
    """The door's task vector (the safe's position) and observed point (site `handle`, its frame's scipy quat)."""

    rand_low = (0.0, 0.85, 0.15)
    rand_high = (0.1, 0.95, 0.15)

    def object_pose(self, data):
        site = self.mj_model.site("handle").id
        return data.site_xpos[site], scipy_quat_from_matrix(data.site_xmat[site].reshape(3, 3))


# sawyer_door_lock.xml: the same safe, its door fixed (no hinge), with a lock lever on hinge `lock_hinge` (axis y,
# range [0, 1.57], damping 2, armature 0.001; Meta-World leaves the joint unnamed): q = 0 horizontal (unlocked),
# pointing +x from the hinge, q = pi/2 pointing down (locked). Colliding (Meta-World's `dl_col`): the lever box
# `lock_lever`, the lock's base `lock_base` behind it and the door panel `lock_door_panel`, paired per task with
# what touches them under its expert (measured); the handle and the frame are visual. Sites `lockStartLock` /
# `lockStartUnlock` on the lever are the observed points of door-lock / door-unlock.
LOCK_DOOR_BODIES = f"""
    <body name="door" pos="0 0.9 0.15">
{SAFE_FRAME}      <body name="door_link" pos="-0.185 -0.1 0">
        <geom name="lock_door_panel" type="box" pos="0.185 0 0" size="0.184 0.01 0.124" rgba="0.3 0.32 0.35 1" {_DL_COL}/>
        <geom name="lock_base" type="box" pos="0.185 -0.009 0.061" size="0.047 0.013 0.047" rgba="0.75 0.75 0.75 1" {_DL_COL}/>
        <geom type="box" pos="0.325 -0.006 -0.05" size="0.028 0.012 0.028" rgba="0.75 0.75 0.75 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0.325 -0.065 -0.05" quat="0.707388 0.706825 0 0" size="0.013 0.013 0.047"
              rgba="0.75 0.75 0.75 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0.381 -0.12 -0.05" quat="0.707388 0 0.706825 0" size="0.019 0.019 0.075"
              rgba="0.75 0.75 0.75 1" contype="0" conaffinity="0"/>
        <body name="lock_link" pos="0.185 -0.018 0.061">
          <inertial pos="0.042 -0.024 0" mass="0.001" diaginertia="1.53666667e-07 8.66666667e-07 9.53666667e-07"/>
          <joint name="lock_hinge" type="hinge" axis="0 1 0" range="0 1.57" damping="2" armature="0.001"/>
          <geom name="lock_lever" type="box" pos="0.042 -0.024 0" size="0.05 0.019 0.01" rgba="0.75 0.75 0.75 1" {_DL_COL}/>
          <site name="lockStartLock" pos="0.09 -0.04 0.01" size="0.005"/>
          <site name="lockStartUnlock" pos="0.09 -0.04 -0.01" size="0.005"/>
        </body>
      </body>
    </body>
"""
LOCK_LENGTH = 0.1  # Meta-World's `_lock_length`: the margin of the lock's in-place reward, m
LOCK_SUCCESS = 0.02  # success: the observed point within 2 cm of the target along the task's axis, m
LOCK_SCALE = (0.25, 1.0, 0.5)  # Meta-World's weights (x, y, z) of the reach offset in both families' rewards


class DoorLockEnv(SawyerEnv):
    """The lock families: the safe at the task vector, the lever at `lock_q`, observed at site `observed_site`.

    Subclasses set `lock_q` (the lever angle at reset, rad; None: as the settle leaves it), `observed_site`,
    `target_offset` (target = the lever's hinge + this, m) and `pairs`.
    """

    rand_low = (-0.1, 0.8, 0.15)  # the safe; Meta-World's _random_reset_space (both families)
    rand_high = (0.1, 0.85, 0.15)
    mocap_low = (-0.5, 0.40, -0.15)  # Meta-World's hand_low for both families
    lock_q: float | None
    observed_site: str
    target_offset: tuple[float, float, float]
    pairs: tuple[tuple[str, str], ...]

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=LOCK_DOOR_BODIES, pairs=self.pairs)

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos if self.lock_q is None else settled_qpos.at[self.qpos_address("lock_hinge")].set(self.lock_q)
        # Meta-World's obj_init_pos: body `lock_link`'s position (the lever's hinge); `door_link` and `lock_link`
        # are unrotated, so it is the safe's position plus their two MJCF offsets.
        model = self.mj_model
        lock = rand_vec + jnp.asarray(model.body("door_link").pos + model.body("lock_link").pos)
        episode = {"target_pos": lock + jnp.array(self.target_offset), "obj_init_pos": lock}
        return qpos, {"door": rand_vec}, episode

    def object_pose(self, data):
        site = self.mj_model.site(self.observed_site).id
        return data.site_xpos[site], data.xquat[self.mj_model.body("door_link").id]  # the fixed door: (1, 0, 0, 0)
