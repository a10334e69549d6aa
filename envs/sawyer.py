"""`SawyerEnv`: the step pipeline, observation and reset shared by every Meta-World task (docs/metaworld.md §1.4-1.7).

A task module subclasses `SawyerEnv` and provides its scene (`scene_spec`), its task-vector ranges,
where its objects go for a task vector (`layout`), what it observes of them (`object_pose`) and its
reward (`reward`). Everything here is a pure function of arrays: `reset` and `step` jit and vmap.
Tasks find their joints' entries of qpos / qvel by joint name (`qpos_address`, `dof_address`), never
by position: the addresses are host ints looked up once per model, so the jitted code indexes with
constants.
The physics (a step's substeps, a reset's kinematics) runs on MJX's JAX implementation or on MuJoCo
Warp (`SawyerEnv(impl="warp")`, `envs.make(name, impl=...)`; envs/impls.py, envs/warp_physics.py);
everything else here is the same code for both.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Mapping
from typing import ClassVar

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from envs import impls, scene, warp_physics
from envs.core import ACTION_SIZE, EPISODE_LENGTH, OBS_SIZE, State, Task, sanitize_action

ACTION_SCALE = 0.01  # m of mocap motion per unit action
MOCAP_LOW = np.array([-0.5, 0.40, 0.05])
MOCAP_HIGH = np.array([0.5, 1.0, 0.5])
HAND_OBS_LOW = np.array([-0.525, 0.348, -0.0525])
HAND_OBS_HIGH = np.array([0.525, 1.025, 0.7])
FRAME_SIZE = 18  # hand (3) + gripper (1) + object 1 pos/quat (7) + object 2 pos/quat (7, zeros in one-object tasks)
# The robot's joints (envs/assets/sawyer.xml): the arm, then the two finger slides.
ARM_JOINTS = tuple(f"right_j{i}" for i in range(7))
FINGER_JOINTS = ("r_close", "l_close")


def recorded_qpos_address(ref: Mapping[str, np.ndarray], body: str) -> int:
    """The first qpos entry of `body`'s joint in data recorded from Meta-World (its own qpos layout).

    Args:
      ref: a recording of scripts/record_metaworld_reference.py (its `meta` lists Meta-World's joints).
      body: the body the joint moves (Meta-World leaves some joints unnamed; its bodies are named).
    """
    joints = [j for j in json.loads(str(ref["meta"]))["joints"] if j["body"] == body]
    if len(joints) != 1:
        raise ValueError(f"the recording has {len(joints)} joints on body {body!r}; expected 1")
    return int(joints[0]["qposadr"])


def quat_rotate(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotates v (..., 3) by the unit quaternion (..., 4) in MuJoCo's (w, x, y, z) order (numpy, host side)."""
    w, xyz = quat[..., :1], quat[..., 1:]
    t = 2.0 * np.cross(xyz, v)
    return v + w * t + np.cross(xyz, t)


def recorded_body_point(ref: Mapping[str, np.ndarray], body: str, local) -> np.ndarray:
    """World position (..., 3) of the point `local` (3,) (m, in `body`'s frame) of a free body, from the
    qpos of data recorded from Meta-World (e.g. a site Meta-World's reward reads: peg-insert-side's pegHead)."""
    qpos, joint = ref["qpos"], recorded_qpos_address(ref, body)
    pos, quat = qpos[..., joint : joint + 3], qpos[..., joint + 3 : joint + 7]
    quat = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    return pos + quat_rotate(quat, np.broadcast_to(np.asarray(local, np.float64), pos.shape))


def scipy_quat_from_matrix(mat: jax.Array) -> jax.Array:
    """Rotation matrix (3, 3) -> quaternion (x, y, z, w) exactly as `scipy Rotation.from_matrix().as_quat()`.

    scipy picks the largest of (m00, m11, m22, trace) and builds that component first, so the dominant
    component comes out positive (Shepperd's method); Meta-World observes this convention for most tasks.
    """
    trace = mat[0, 0] + mat[1, 1] + mat[2, 2]
    decision = jnp.array([mat[0, 0], mat[1, 1], mat[2, 2], trace])
    choice = jnp.argmax(decision)

    def from_diagonal(i):
        j, k = (i + 1) % 3, (i + 2) % 3
        q = jnp.zeros(4)
        q = q.at[i].set(1.0 - decision[3] + 2.0 * mat[i, i])
        q = q.at[j].set(mat[j, i] + mat[i, j])
        q = q.at[k].set(mat[k, i] + mat[i, k])
        return q.at[3].set(mat[k, j] - mat[j, k])

    from_trace = jnp.array([mat[2, 1] - mat[1, 2], mat[0, 2] - mat[2, 0], mat[1, 0] - mat[0, 1], 1.0 + trace])
    candidates = jnp.stack([from_diagonal(0), from_diagonal(1), from_diagonal(2), from_trace])
    q = candidates[choice]
    return q / jnp.linalg.norm(q)


class SawyerEnv:
    """One task family on MJX: a Meta-World v3 family, or any task on the Sawyer scene (`envs.register`).

    Class attributes a task sets:
      name: the family's name, e.g. "push-v3" (Meta-World's for its families).
      rand_low, rand_high: bounds of the task vector, Meta-World's `_random_reset_space` (1 to 6
        entries; Meta-World's have 3 or 6), metres.
      goal_low, goal_high: `goal_space` bounds (clip obs[36:39] when the goal is observable).
      hand_init_pos: (3,) settle target of the hand.
      min_object_goal_xy: Meta-World's rejection threshold between rand[0:2] and rand[3:5] (0: none).
      mocap_low: (3,) lower bound of the mocap target (Meta-World's hand_low; lever-pull lowers z).
      settle_steps: env steps of the reset's settle (Meta-World's 50; box-close's reset steps once more).
      episode_length: steps until `truncation` (Meta-World's max_path_length, 500).

    Instance attribute `impl`: "jax" or "warp", the physics implementation it was built for.
    """

    name: ClassVar[str]
    rand_low: ClassVar[tuple[float, ...]]
    rand_high: ClassVar[tuple[float, ...]]
    goal_low: ClassVar[tuple[float, float, float]]
    goal_high: ClassVar[tuple[float, float, float]]
    hand_init_pos: ClassVar[tuple[float, float, float]] = (0.0, 0.6, 0.2)
    min_object_goal_xy: ClassVar[float] = 0.0
    mocap_low: ClassVar[tuple[float, float, float]] = tuple(MOCAP_LOW)
    settle_steps: ClassVar[int] = scene.SETTLE_STEPS  # env steps of the reset's settle (`scene.settle`)

    observation_size = OBS_SIZE
    action_size = ACTION_SIZE
    episode_length = EPISODE_LENGTH

    def __init__(self, impl: str = "jax") -> None:
        """Builds the task's scene for physics implementation `impl`, "jax" or "warp" (envs/impls.py).

        Raises:
          ValueError: for an `impl` other than "jax" or "warp"; ImportError: for "warp" without warp-lang.
        """
        self.impl: str = impls.check(impl, allow_auto=False)
        if impl == "warp":
            impls.require_warp()
        mj_model = scene.build_model(self.scene_spec())
        self._warp: warp_physics.WarpPhysics | None = None
        if impl == "warp":
            self._warp = warp_physics.WarpPhysics(self.name, mj_model)
            self.mjx_model = self._warp.model
        else:
            self.mjx_model = mjx.put_model(mj_model)
        self._bind(mj_model, scene.settle(mj_model, self.hand_init_pos, self.settle_steps), mj_model.body_pos)
        self._data0 = self._warp.data0 if self._warp else mjx.make_data(self.mjx_model)

    def _bind(self, mj_model: mujoco.MjModel, settled: scene.SettledState, body_pos: np.ndarray, prefix: str = "") -> None:
        """Binds the task code to a compiled scene: the model it looks its bodies, geoms and sites up in,
        its joints' addresses, the robot's ids, the settled state and the bodies' placements before a
        task variant moves any (`body_pos`, (nbody, 3) m).

        `prefix`: the prefix of this family's names in a scene that holds other families' bodies too
        (envs/union.py); the task code keeps its own names, and the other families' joints (names with
        another `scene.FAMILY_PREFIX`) are not this family's.
        """
        self.mj_model = scene.FamilyModel(mj_model, prefix) if prefix else mj_model
        self.settled = settled
        self._body_pos0 = np.asarray(body_pos, np.float32)
        joints = [mj_model.joint(j) for j in range(mj_model.njnt)]
        own = {j.name: scene.local_name(j.name, prefix) for j in joints if j.name}
        self._qpos_address = {own[j.name]: int(j.qposadr[0]) for j in joints if j.name and own[j.name]}
        self._dof_address = {own[j.name]: int(j.dofadr[0]) for j in joints if j.name and own[j.name]}
        self._robot_dofs = self._address_range(self._dof_address, ARM_JOINTS + FINGER_JOINTS)
        ids = self.mj_model
        self._hand = ids.body("hand").id
        self._left_pad, self._right_pad = ids.body("leftpad").id, ids.body("rightpad").id
        self._left_claw, self._right_claw = ids.body("leftclaw").id, ids.body("rightclaw").id
        self._ee_sites = jnp.array([ids.site("rightEndEffector").id, ids.site("leftEndEffector").id])

    # ----------------------------------------------------------------------------- joint addresses
    def qpos_address(self, joint: str) -> int:
        """The first qpos entry of joint `joint` (a free joint's 7 entries: pos (3) then quat (4))."""
        return self._lookup(self._qpos_address, joint)

    def dof_address(self, joint: str) -> int:
        """The first qvel (dof) entry of joint `joint` (a free joint's 6: linear (3) then angular (3))."""
        return self._lookup(self._dof_address, joint)

    def _lookup(self, addresses: Mapping[str, int], joint: str) -> int:
        if joint not in addresses:
            raise ValueError(f"{self.name} has no joint {joint!r}; its named joints: {', '.join(addresses)}")
        return addresses[joint]

    def _address_range(self, addresses: Mapping[str, int], joints: tuple[str, ...]) -> slice:
        """The slice of consecutive one-entry joints `joints`, in that order (a ValueError otherwise)."""
        first = self._lookup(addresses, joints[0])
        found = tuple(self._lookup(addresses, j) for j in joints)
        if found != tuple(range(first, first + len(joints))):
            raise ValueError(f"{self.name}: joints {', '.join(joints)} are not consecutive (addresses {found})")
        return slice(first, first + len(joints))

    @staticmethod
    def object_goal_xy(rand_vec):
        """The two xy points Meta-World's reset keeps `min_object_goal_xy` apart (np or jnp arrays)."""
        return rand_vec[0:2], rand_vec[3:5]

    def object_and_goal_layout(self, joint: str, rand_vec, settled_qpos, on_table: bool = False, z: float | None = None):
        """`layout` of a free object (free joint `joint`) at rand_vec[0:3] with the goal at rand_vec[3:6];
        no fixture moves. `on_table`: both at the object's settled height instead (the vector's z
        entries ignored, as Meta-World's push families do). `z`: the object at this height instead of
        rand_vec[2] (Meta-World's `init_config` height, e.g. box-close's lid, soccer's ball); the goal
        keeps rand_vec[5]."""
        if on_table and z is not None:
            raise ValueError("object_and_goal_layout: pass on_table or z, not both")
        address = self.qpos_address(joint)
        obj_init, target = jnp.asarray(rand_vec[0:3]), jnp.asarray(rand_vec[3:6])
        if on_table:
            z_rest = settled_qpos[address + 2]  # the object sinks ~0.6 mm into the table while settling
            obj_init, target = obj_init.at[2].set(z_rest), target.at[2].set(z_rest)
        if z is not None:
            obj_init = obj_init.at[2].set(z)
        qpos = settled_qpos.at[address : address + 3].set(obj_init)
        return qpos, {}, {"target_pos": target, "obj_init_pos": obj_init}

    # ----------------------------------------------------------------------------- task interface
    def scene_spec(self) -> scene.SceneSpec:
        """The task's bodies and contact pairs."""
        raise NotImplementedError

    def layout(self, rand_vec: jax.Array, settled_qpos: jax.Array) -> tuple[jax.Array, dict[str, jax.Array], dict[str, jax.Array]]:
        """Places the task's objects for a task vector (the task part of `reset_model`).

        Args:
          rand_vec: (k,) the task vector (k = len(rand_low)).
          settled_qpos: (nq,) qpos after the settle.
        Returns:
          qpos (nq,), positions of the bodies Meta-World moves per task {body name: (3,) relative to
          its parent, i.e. `model.body_pos`}, episode constants (at least `target_pos` (3,) and
          `obj_init_pos` (3,)).
        """
        raise NotImplementedError

    def object_pose(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        """obs[4:7] and obs[7:11]: the observed object point (3,) and its quaternion (4,)."""
        raise NotImplementedError

    def second_object_pose(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        """obs[11:14] and obs[14:18]: a second observed object's point (3,) and quaternion (4,), as
        Meta-World's two-object tasks observe (stick-push's thermos, hammer's nail); zeros by default."""
        return jnp.zeros(3), jnp.zeros(4)

    def reward(self, obs: jax.Array, action: jax.Array, live: dict[str, jax.Array], episode: dict[str, jax.Array]) -> tuple[jax.Array, jax.Array]:
        """Meta-World reward v2 and success for one step.

        Args:
          obs: (39,) clipped observation of this step.
          action: (4,) sanitised action.
          live: simulator quantities after the step: `tcp`, `left_pad`, `right_pad` (3,), `qpos` (nq,)
            (find a joint's entries with `qpos_address`), plus task-specific entries from `live_extra`.
          episode: constants fixed at reset (`target_pos`, `obj_init_pos`, `init_tcp`, ...).
        Returns:
          reward () in [0, 10], success () in {0, 1}.
        """
        raise NotImplementedError

    def body_pose(self, data: mjx.Data, body: str) -> tuple[jax.Array, jax.Array]:
        """A common `object_pose`: `body`'s origin (3,) and its raw MuJoCo (w, x, y, z) quaternion (4,), which
        Meta-World observes as is for the objects whose `_get_quat_objects` reads `data.body(...).xquat`."""
        body_id = self.mj_model.body(body).id
        return data.xpos[body_id], data.xquat[body_id]

    def body_and_geom_pose(self, data: mjx.Data, body: str, geom: str) -> tuple[jax.Array, jax.Array]:
        """A common `object_pose`: `body`'s origin (3,) and `geom`'s orientation as a scipy (x, y, z, w) quaternion."""
        body_id, geom_id = self.mj_model.body(body).id, self.mj_model.geom(geom).id
        return data.xpos[body_id], scipy_quat_from_matrix(data.geom_xmat[geom_id].reshape(3, 3))

    def live_extra(self, data: mjx.Data) -> dict[str, jax.Array]:
        """Task-specific live quantities the reward reads (default none)."""
        return {}

    # Episode constants beyond target_pos/obj_init_pos/init_tcp/hand_init_pos that `reward` reads, by
    # their name in the recorded Meta-World reference data (tests/data/metaworld/<task>.npz).
    reference_episode_keys: ClassVar[tuple[str, ...]] = ()

    def reference_live(self, ref: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """`live_extra`'s entries computed from recorded reference data (qpos, ...); default none.

        The recorded qpos is in Meta-World's layout: find a joint there with `recorded_qpos_address`.
        """
        return {}

    # ----------------------------------------------------------------------------- shared pipeline
    def _model(self, body_pos: jax.Array) -> mjx.Model:
        """The MJX model with this task variant's body placements (batched per env under vmap)."""
        return self.mjx_model.replace(body_pos=body_pos)

    def _kinematics(self, model: mjx.Model, data: mjx.Data) -> mjx.Data:
        return kinematics(self._warp, model, data)

    def _physics(self, model: mjx.Model, data: mjx.Data) -> mjx.Data:
        return physics(self._warp, model, data)

    @property
    def rand_size(self) -> int:
        return len(self.rand_low)

    def live(self, data: mjx.Data) -> dict[str, jax.Array]:
        tcp = jnp.mean(data.site_xpos[self._ee_sites], axis=0)
        return {
            "tcp": tcp,
            "left_pad": data.xpos[self._left_pad],
            "right_pad": data.xpos[self._right_pad],
            "qpos": data.qpos,
            **self.live_extra(data),
        }

    def frame(self, data: mjx.Data) -> jax.Array:
        """The unclipped current 18-d frame: hand pos, gripper opening, object pos/quat, second object pos/quat."""
        finger_gap = jnp.linalg.norm(data.xpos[self._right_claw] - data.xpos[self._left_claw])
        gripper = jnp.clip(finger_gap / 0.1, 0.0, 1.0)
        obj_pos, obj_quat = self.object_pose(data)
        second_pos, second_quat = self.second_object_pose(data)
        return jnp.concatenate([data.xpos[self._hand], gripper[None], obj_pos, obj_quat, second_pos, second_quat])

    def goal_obs(self, episode: dict[str, jax.Array], goal_observable: jax.Array) -> jax.Array:
        return jnp.where(goal_observable, episode["target_pos"], 0.0)

    def observation_bounds(self, goal_observable: bool) -> tuple[np.ndarray, np.ndarray]:
        """Meta-World's `observation_space` bounds, (39,) float64 each: per frame the hand box (m), the
        gripper [-1, 1] and unbounded object slots; then the task's `goal_space` if the goal is
        observable, otherwise [0, 0]."""
        inf = np.full(14, np.inf)
        frame_low, frame_high = np.concatenate([HAND_OBS_LOW, [-1.0], -inf]), np.concatenate([HAND_OBS_HIGH, [1.0], inf])
        goal_low, goal_high = (self.goal_low, self.goal_high) if goal_observable else (np.zeros(3), np.zeros(3))
        return np.concatenate([frame_low, frame_low, goal_low]), np.concatenate([frame_high, frame_high, goal_high])

    def clip_obs(self, obs: jax.Array, goal_observable: jax.Array) -> jax.Array:
        """Clips to Meta-World's observation space (`observation_bounds`); goal_observable may be traced."""
        (low, high), (hidden_low, hidden_high) = self.observation_bounds(True), self.observation_bounds(False)
        return jnp.clip(obs, jnp.where(goal_observable, low, hidden_low), jnp.where(goal_observable, high, hidden_high))

    def initial_state(self, task: Task) -> tuple[jax.Array, jax.Array, jax.Array, dict[str, jax.Array]]:
        """What a reset starts the physics from, before any kinematics: qpos (nq,), qvel (nv,), body_pos
        (nbody, 3) m (the fixtures placed for `task.rand_vec`) and the episode constants."""
        rand_vec = task.rand_vec[: self.rand_size]
        qpos, placed, episode = self.layout(rand_vec, jnp.asarray(self.settled.qpos))
        body_pos = jnp.asarray(self._body_pos0)
        for body, pos in placed.items():
            body_pos = body_pos.at[self.mj_model.body(body).id].set(pos)
        robot = self._robot_dofs  # the arm and fingers keep their settled velocity; objects start at rest
        qvel = jnp.zeros(self.mj_model.nv).at[robot].set(jnp.asarray(self.settled.qvel[robot]))
        episode = {
            "init_tcp": jnp.asarray(self.settled.tcp),
            "hand_init_pos": jnp.asarray(self.hand_init_pos),
            **episode,
        }
        return qpos, qvel, body_pos, episode

    def first_observation(self, data: mjx.Data, episode: dict[str, jax.Array], task: Task) -> tuple[jax.Array, jax.Array]:
        """The reset's frame (18,) and observation (39,) of `data` after its kinematics."""
        frame = self.frame(data)
        return frame, jnp.concatenate([frame, frame, self.goal_obs(episode, task.goal_observable)])

    def reset(self, rng: jax.Array, task: Task) -> State:
        """Resets to the task's initial state (the settled robot, objects placed from `task.rand_vec`).

        `rng` is unused (Meta-World's reset is a deterministic function of the task vector); it is kept
        for the Brax/Playground signature.
        """
        del rng
        qpos, qvel, body_pos, episode = self.initial_state(task)
        data = initial_data(self._data0, qpos, qvel, jnp.asarray(self.hand_init_pos, jnp.float32))
        # Positions only: the observation needs kinematics, and every step starts with a full forward pass.
        data = self._kinematics(self._model(body_pos), data)
        frame, obs = self.first_observation(data, episode, task)
        return reset_state(data, frame, obs, body_pos, episode, task)

    def observe(self, data: mjx.Data, state: State, action: jax.Array, episode: dict[str, jax.Array]) -> tuple[jax.Array, ...]:
        """A step's frame (18,), clipped observation (39,), reward () and success () from the data after
        its physics; `state` is the state before the step, `episode` this family's episode constants."""
        task = state.info["task"]
        frame = self.frame(data)
        obs = jnp.concatenate([frame, state.info["prev_frame"], self.goal_obs(episode, task.goal_observable)])
        obs = self.clip_obs(obs, task.goal_observable)
        reward, success = self.reward(obs, action, self.live(data), episode)
        return frame, obs, reward, success

    def step(self, state: State, action: jax.Array) -> State:
        """One Meta-World step: mocap increment, 5 physics substeps, observation, reward (docs/metaworld.md §1.4)."""
        action = sanitize_action(action)
        data = actuate(state.data, action, jnp.asarray(self.mocap_low, jnp.float32))
        data = self._physics(self._model(state.info["body_pos"]), data)
        frame, obs, reward, success = self.observe(data, state, action, state.info["episode"])
        return stepped_state(state, data, frame, obs, reward, success, self.episode_length)

    @functools.cached_property
    def jit_reset(self):
        return jax.jit(self.reset)

    @functools.cached_property
    def jit_step(self):
        return jax.jit(self.step)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})" if self.impl == "jax" else f"{type(self).__name__}({self.name!r}, impl={self.impl!r})"


def kinematics(warp: warp_physics.WarpPhysics | None, model: mjx.Model, data: mjx.Data) -> mjx.Data:
    """A reset's positions (`mjx.kinematics`; on MuJoCo Warp (`warp`) also the world-static geoms' poses)."""
    return warp.kinematics(model, data) if warp else mjx.kinematics(model, data)


def physics(warp: warp_physics.WarpPhysics | None, model: mjx.Model, data: mjx.Data) -> mjx.Data:
    """One env step's physics: `scene.FRAME_SKIP` substeps, then the kinematics of the new qpos (on
    MuJoCo Warp if `warp` is given, else on MJX's JAX impl)."""
    if warp:
        return warp.step(model, data)
    data = jax.lax.fori_loop(0, scene.FRAME_SKIP, lambda _, d: mjx.step(model, d), data)
    return mjx.kinematics(model, data)


def initial_data(data0: mjx.Data, qpos: jax.Array, qvel: jax.Array, hand_init_pos: jax.Array) -> mjx.Data:
    """`data0` (an initial `mjx.Data`) at a reset's qpos (nq,) and qvel (nv,), the mocap at the hand's
    start `hand_init_pos` (3,) m."""
    mocap_quat = jnp.asarray(scene.MOCAP_QUAT, jnp.float32)[None]
    return data0.replace(qpos=qpos, qvel=qvel, mocap_pos=hand_init_pos[None], mocap_quat=mocap_quat)


def actuate(data: mjx.Data, action: jax.Array, mocap_low: jax.Array) -> mjx.Data:
    """`data` with a sanitised action (4,) applied: the mocap target moved by `ACTION_SCALE` per unit and
    clipped to [mocap_low (3,), MOCAP_HIGH] m, and the gripper's two position targets set."""
    target = jnp.clip(data.mocap_pos[0] + action[:3] * ACTION_SCALE, mocap_low, MOCAP_HIGH)
    return data.replace(mocap_pos=target[None], ctrl=jnp.array([action[3], -action[3]]))


def reset_state(data: mjx.Data, frame: jax.Array, obs: jax.Array, body_pos: jax.Array, episode, task: Task) -> State:
    """The State a reset returns (`State`'s fields; `episode`: the per-episode constants)."""
    zero = jnp.zeros(())
    info = {
        "success": zero,
        "truncation": zero,
        "steps": jnp.zeros((), jnp.int32),
        "prev_frame": frame,
        "body_pos": body_pos,
        "episode": episode,
        "task": task,
    }
    return State(data=data, obs=obs, reward=zero, done=zero, metrics={"success": zero, "reward": zero}, info=info)


def stepped_state(state: State, data: mjx.Data, frame: jax.Array, obs: jax.Array, reward: jax.Array,
                  success: jax.Array, episode_length: int) -> State:
    """The State a step returns from the one before it and what the step computed."""
    steps = state.info["steps"] + 1
    truncation = (steps >= episode_length).astype(jnp.float32)
    info = {**state.info, "success": success, "truncation": truncation, "steps": steps, "prev_frame": frame}
    return State(data=data, obs=obs, reward=reward, done=truncation, metrics={"success": success, "reward": reward}, info=info)
