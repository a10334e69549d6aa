"""Several task families stepped as one physics call per env step: the union scene (GitHub issue 17 item 2).

`envs.VectorEnv` steps a mixed batch one family after another, each on its own compiled model. On a
GPU at the meta-iteration's sizes every such step is launch-bound (ML10 under MuJoCo Warp: ten family
steps of ~2.8 ms each per env step at 20 envs per family), so a mixed batch pays for its number of
families. A union scene holds every family's task bodies in one Sawyer scene (each family's names
prefixed `f<i>_`, `scene.family_prefix`) with every family's contact pairs; each env's family decides
which objects are in play, and the others are parked `PARK_SPACING` metres per family along +x,
outside the robot's reach (the mocap box ends at |x| = 0.5 m): the fixtures by their `body_pos`, the
free objects by their free joint's position, resting as they settled in their own scene. One
`mjx.step` (or one Warp call) then steps the whole mixed batch; reward, observation and reset run each
family's own code (`SawyerEnv` bound to the union scene through `scene.FamilyModel`) and are selected
by the env's family.

What it costs and when it pays (benchmarks/RESULTS.md §7): under Warp on one H100 ML10's union steps
200 envs in 5.6 ms against ~28 ms for ten family steps; from ~8 k envs on the family-by-family step
is cheaper (the upper bound of one union, every object in place). Under MJX's JAX impl every env pays
for its union's dofs and candidate pairs (ML10's two unions: 2.5x a family's step per env on the CPU),
so `UnionVectorEnv` is a GPU design and the CPU keeps `VectorEnv`; a ten-family program compiles 4-6x
faster as unions, though.

Fidelity: an env's own bodies move exactly as in its family's scene up to the solver's rounding (the
other families' dofs are decoupled from them: no pair joins two families' bodies, and the parked ones
touch only the table far away); its reset state is its family's own settle (`scene.settle` of the
family's scene) placed into the union's layout. Families whose scenes differ in a global option (the
friction cone, the table) cannot share a union: `scene_groups` splits a batch's families into groups
that can, and `UnionVectorEnv` steps one union per group (ML10: the three cylinder families with the
elliptic cone, the seven others with the pyramidal one: two physics calls per env step instead of ten).
`UnionVectorEnv(..., cone="elliptic")` puts every family of a table on Meta-World's elliptic cone
instead (ML10: one call; the pyramidal families' contacts then differ from their own scenes', as
Meta-World's do: peg-insert-side's scripted expert succeeds on 80 % of the tests' 20 variants there and
86 % of 50, against >= 90 % and 92 % in its own scene; tests/test_union.py, benchmarks/expert_rate.py).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import re
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from envs import impls, registry, scene, vector, warp_physics
from envs.core import ACTION_SIZE, OBS_SIZE, State, Task, sanitize_action
from envs.sawyer import (
    SawyerEnv,
    actuate,
    initial_data,
    kinematics,
    physics,
    reset_state,
    stepped_state,
)

UNION_CONES = ("pyramidal", "elliptic")  # MuJoCo's friction cones a union may be forced onto
PARK_SPACING = 2.0  # m along +x between the parked copies of the families not in play (the mocap box ends at |x| = 0.5 m)

_NAME = re.compile(r'\bname="([^"]+)"')
# MJCF attributes whose value names an element (renamed with it); others (`type="box"`, ...) are kept.
_REFERENCES = ("name", "body", "body1", "body2", "geom", "geom1", "geom2", "joint", "joint1", "joint2", "site", "mesh",
               "material", "texture", "hfield", "tendon", "target", "childclass", "class")


def prefixed(spec: scene.SceneSpec, prefix: str) -> scene.SceneSpec:
    """`spec` with every name its bodies and assets define (and every reference to one) prefixed."""
    defined = set(_NAME.findall(spec.bodies)) | set(_NAME.findall(spec.assets))
    clashes = sorted(n for n in defined if scene.FAMILY_PREFIX.match(n))
    if clashes:
        raise ValueError(f"{spec.name}: names {clashes} look like a union scene's family prefix (f<i>_); rename them")

    def rename(text: str) -> str:
        return re.sub(r'\b(\w+)="([^"]+)"', lambda m: f'{m.group(1)}="{prefix}{m.group(2)}"'
                      if m.group(1) in _REFERENCES and m.group(2) in defined else m.group(0), text)

    pairs = tuple((*(prefix + g if g in defined else g for g in pair[:2]), pair[2] if len(pair) > 2 else spec.condim)
                  for pair in spec.pairs)
    return scene.SceneSpec(name=spec.name, bodies=rename(spec.bodies), pairs=pairs, table=spec.table,
                           assets=rename(spec.assets), cone=spec.cone, condim=spec.condim)


def scene_options(spec: scene.SceneSpec) -> tuple[str, str]:
    """The scene-wide options a union's families must share: (table, friction cone)."""
    return spec.table, spec.cone


def union_spec(specs: Sequence[scene.SceneSpec], cone: str | None = None) -> scene.SceneSpec:
    """One scene with every spec's bodies, assets and pairs (spec i's names prefixed `scene.family_prefix(i)`).

    Args:
      specs: the families' scenes, which must share a table and (unless `cone` is given) a friction cone.
      cone: the union's friction cone instead of the families' shared one ("elliptic": Meta-World's own,
        which our per-family scenes keep for the cylinder families only, for MJX's speed; a union on it
        changes the other families' contacts from their own scenes').

    Raises:
      ValueError: naming each family's option, for specs that differ in the table or the cone.
    """
    if not specs:
        raise ValueError("a union scene needs at least one family")
    if cone not in (None, *UNION_CONES):
        raise ValueError(f"cone must be None (the families' own) or one of {', '.join(map(repr, UNION_CONES))}; got {cone!r}")
    for option, values in (("table", [s.table for s in specs]), ("cone", [s.cone for s in specs])):
        if len(set(values)) > 1 and not (option == "cone" and cone is not None):
            listed = ", ".join(f"{s.name}: {v}" for s, v in zip(specs, values))
            raise ValueError(f"families in one union scene must share the {option}; got {listed} (envs.union.scene_groups "
                             "splits families into groups that can)")
    parts = [prefixed(s, scene.family_prefix(i)) for i, s in enumerate(specs)]
    return scene.SceneSpec(name="union:" + ",".join(s.name for s in specs), bodies="".join(p.bodies for p in parts),
                           pairs=sum((p.pairs for p in parts), ()), table=specs[0].table,
                           assets="".join(p.assets for p in parts), cone=cone or specs[0].cone)


def scene_groups(family_names: Sequence[str], cone: str | None = None) -> tuple[tuple[str, ...], ...]:
    """`family_names` split into the groups one union scene each can hold (same `scene_options`; with
    `cone` given, the same table only), in the order of each group's first family, each group in the
    given order."""
    groups: dict[tuple[str, ...], list[str]] = {}
    for name in family_names:
        table, own_cone = scene_options(registry.make(name).scene_spec())
        groups.setdefault((table,) if cone else (table, own_cone), []).append(name)
    return tuple(tuple(g) for g in groups.values())


@functools.cache
def shared_bodies() -> int:
    """Bodies every scene has before the task's (the world, the robot, the mocap): ids below this are shared."""
    return scene.build_model(scene.SceneSpec(name="bare", bodies="", pairs=())).nbody


def _first_task_joint(model: mujoco.MjModel) -> int:
    """The first joint of a task body (the robot's joints come first in every scene); njnt if none."""
    return next((j for j in range(model.njnt) if model.jnt_bodyid[j] >= shared_bodies()), model.njnt)


def robot_size(model: mujoco.MjModel) -> tuple[int, int]:
    """The robot's qpos entries and dofs, the leading ones of every scene's qpos and qvel."""
    j = _first_task_joint(model)
    return (int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])) if j < model.njnt else (model.nq, model.nv)


class UnionEnv:
    """Task families `family_names` in one union scene: the `TaskEnv` API (`reset(rng, task)`,
    `step(state, action)`, jit and vmap) for a task of any of them, one physics call per step.

    Each env's family is its `task.family` (`envs.task_names()` index); a task of a family outside the
    union gives NaN observations and rewards. `cone`: the union's friction cone if not the families'
    shared one (`union_spec`). `members[i]` is family i's `SawyerEnv` bound to the union
    scene (with the other families parked): on its own it resets and steps that family in the union.

    Raises:
      ValueError: for an unknown family, a repeated one, families that cannot share a scene
        (`union_spec`) or a bad `impl`, before anything is compiled; ImportError for "warp" without warp-lang.
    """

    observation_size = OBS_SIZE
    action_size = ACTION_SIZE

    def __init__(self, family_names: Sequence[str], impl: str = "jax", cone: str | None = None) -> None:
        names = vector.check_batch(family_names, 1)  # known families of one episode length
        if len(set(names)) != len(names):
            raise ValueError(f"a union scene holds each family once; got {list(names)}")
        impl = impls.resolve(impls.check(impl))
        if impl == "warp":
            impls.require_warp()
        own = [registry.make(n) for n in names]  # each family in its own scene (jax impl: specs, settle)
        self.family_names, self.impl, self.episode_length = names, impl, own[0].episode_length
        spec = union_spec([env.scene_spec() for env in own], cone)
        self.mj_model = scene.build_model(spec)
        self._warp = warp_physics.WarpPhysics(spec.name, self.mj_model) if impl == "warp" else None
        self.mjx_model = self._warp.model if self._warp else mjx.put_model(self.mj_model)
        self._data0 = self._warp.data0 if self._warp else mjx.make_data(self.mjx_model)
        self.members = tuple(self._member(i, own) for i in range(len(own)))
        member_of = np.full(len(registry.task_names()), -1, np.int32)
        member_of[[registry.family_index(n) for n in names]] = np.arange(len(names))
        self._member_of = jnp.asarray(member_of)
        self._mocap_low = jnp.asarray([env.mocap_low for env in own], jnp.float32)
        self._hand_init = jnp.asarray([env.hand_init_pos for env in own], jnp.float32)

    def _member(self, active: int, own: Sequence[SawyerEnv]) -> SawyerEnv:
        """Family `active`'s env bound to the union scene: its settled state and layout as in its own
        scene, every other family parked `PARK_SPACING * (k + 1)` m along +x (k its index)."""
        union, base = self.mj_model, shared_bodies()
        qpos, body_pos = union.qpos0.copy(), union.body_pos.copy()
        first_body = base
        for k, env in enumerate(own):
            model = env.mj_model
            offset = first_body - base  # the family's own body id + offset = its id in the union
            first_body += model.nbody - base
            shift = np.array([PARK_SPACING * (k + 1), 0.0, 0.0]) if k != active else np.zeros(3)
            for j in range(_first_task_joint(model), model.njnt):
                body = int(model.jnt_bodyid[j])
                union_joint = union.body_jntadr[body + offset] + j - model.body_jntadr[body]
                src, dst = model.jnt_qposadr[j], union.jnt_qposadr[union_joint]
                width = (model.jnt_qposadr[j + 1] if j + 1 < model.njnt else model.nq) - src
                qpos[dst : dst + width] = env.settled.qpos[src : src + width]
                if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:  # a free object: parked by its position
                    qpos[dst : dst + 3] += shift
            for b in range(base, model.nbody):
                if model.body_parentid[b] == 0:  # a top-level task body: parked with everything below it
                    body_pos[b + offset] = model.body_pos[b] + shift
        if first_body != union.nbody:
            raise AssertionError(f"union of {self.family_names}: {union.nbody} bodies, its families' scenes add up to {first_body}")
        settled = own[active].settled
        robot_q, robot_v = robot_size(own[active].mj_model)
        qpos[:robot_q] = settled.qpos[:robot_q]
        qvel = np.zeros(union.nv)
        qvel[:robot_v] = settled.qvel[:robot_v]
        member = copy.copy(own[active])
        member.impl, member._warp, member.mjx_model, member._data0 = self.impl, self._warp, self.mjx_model, self._data0
        for cached in ("jit_reset", "jit_step"):
            member.__dict__.pop(cached, None)
        member._bind(union, dataclasses.replace(settled, qpos=qpos, qvel=qvel), body_pos, scene.family_prefix(active))
        return member

    # ----------------------------------------------------------------------------- TaskEnv API
    def _select(self, member: jax.Array, outputs):
        """Family `member`'s entry of `outputs` (one same-shaped tree per member)."""
        return jax.tree.map(lambda *xs: jnp.stack(xs)[member], *outputs)

    def _model(self, body_pos: jax.Array) -> mjx.Model:
        return self.mjx_model.replace(body_pos=body_pos)

    def _member_index(self, task: Task) -> tuple[jax.Array, jax.Array]:
        member = self._member_of[task.family]
        return jnp.maximum(member, 0), member >= 0

    def reset(self, rng: jax.Array, task: Task) -> State:
        """Resets to the task's initial state in its family's layout (`SawyerEnv.reset`), the other
        families parked; `info["episode"]` holds every member's episode constants (the env's family's are used)."""
        del rng
        member, valid = self._member_index(task)
        starts = [m.initial_state(task) for m in self.members]
        qpos, qvel, body_pos = self._select(member, [s[:3] for s in starts])
        episodes = tuple(s[3] for s in starts)
        data = initial_data(self._data0, qpos, qvel, self._hand_init[member])
        data = kinematics(self._warp, self._model(body_pos), data)
        frame, obs = self._select(member, [m.first_observation(data, e, task) for m, e in zip(self.members, episodes)])
        return reset_state(data, frame, jnp.where(valid, obs, jnp.nan), body_pos, episodes, task)

    def step(self, state: State, action: jax.Array) -> State:
        """One Meta-World step of the env's family (`SawyerEnv.step`) on the union scene."""
        action = sanitize_action(action)
        member, valid = self._member_index(state.info["task"])
        data = actuate(state.data, action, self._mocap_low[member])
        model = self._model(state.info["body_pos"])
        data = physics(self._warp, model, data)
        outputs = [m.observe(data, state, action, e) for m, e in zip(self.members, state.info["episode"])]
        frame, obs, reward, success = self._select(member, outputs)
        nan = jnp.where(valid, 0.0, jnp.nan)
        return stepped_state(state, data, frame, obs + nan, reward + nan, success, self.episode_length)

    def __repr__(self) -> str:
        cone = "elliptic" if self.mj_model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC else "pyramidal"
        return f"UnionEnv({list(self.family_names)!r}, impl={self.impl!r}, cone={cone!r})"


class UnionVectorEnv:
    """`envs.VectorEnv`'s batch (`group_size` consecutive envs per family of `family_names`, family-major)
    stepped with one physics call per scene group (`scene_groups`) instead of one per family.

    Same API and State fields as `VectorEnv` (`obs` (B, 39), `reward`, `done`, `info["success"]`,
    `truncation`, `steps`; `data` holds each union's batched State). Each env's family is its task's
    `family`, so the tasks must come in the layout (as `TaskSet.sample` gives them).
    `impl`: "jax", "warp" or "auto" (envs/impls.py); a GPU design (module docstring). `cone`: None
    (one union per cone and table) or a cone every union uses (one union per table: ML10 in one call,
    its seven pyramidal families on the elliptic cone, as in Meta-World).

    Raises:
      ValueError: as `VectorEnv` (unknown families, group_size < 1, unequal episode lengths) and for
        families that appear twice, before anything is compiled.
    """

    observation_size = OBS_SIZE
    action_size = ACTION_SIZE

    def __init__(self, family_names: Sequence[str], group_size: int, impl: str = "jax", cone: str | None = None) -> None:
        self.family_names = vector.check_batch(family_names, group_size)
        if len(set(self.family_names)) != len(self.family_names):
            raise ValueError(f"a UnionVectorEnv steps each family once; got {list(self.family_names)}")
        self.group_size = group_size
        self.batch_size = len(self.family_names) * group_size
        self.cone = cone
        self.unions = tuple(UnionEnv(group, impl, cone) for group in scene_groups(self.family_names, cone))
        self.impl: str = self.unions[0].impl
        self.episode_length: int = self.unions[0].episode_length
        slot = {name: i for i, name in enumerate(self.family_names)}
        self._rows = tuple(np.concatenate([np.arange(slot[n] * group_size, (slot[n] + 1) * group_size) for n in u.family_names])
                           for u in self.unions)
        self._order = np.argsort(np.concatenate(self._rows))  # the unions' rows, concatenated -> the batch's

    def combine(self, union_states: tuple[State, ...]) -> State:
        """The batch State of one batched State per union (the `data` of this env's states)."""
        return vector.batch_state(union_states, lambda trees: jax.tree.map(
            lambda *xs: jnp.concatenate(xs)[self._order], *trees))

    def reset(self, rng: jax.Array, tasks: Task) -> State:
        """Resets every env. tasks: Task batch of `batch_size`, family-major (checked at trace time)."""
        vector.check_tasks(tasks, self.batch_size, len(self.family_names), self.group_size)
        keys = jax.random.split(rng, self.batch_size)
        return self.combine(tuple(jax.vmap(u.reset)(keys[rows], jax.tree.map(lambda x, r=rows: x[r], tasks))
                                  for u, rows in zip(self.unions, self._rows)))

    def step(self, state: State, actions: jax.Array) -> State:
        """Steps every env. actions: (batch_size, 4)."""
        vector.check_actions(actions, self.batch_size)
        return self.combine(tuple(jax.vmap(u.step)(s, actions[rows]) for u, s, rows in zip(self.unions, state.data, self._rows)))

    def __repr__(self) -> str:
        cone = f", cone={self.cone!r}" if self.cone else ""
        return f"UnionVectorEnv({list(self.family_names)!r}, {self.group_size}, impl={self.impl!r}{cone})"
