"""The physics of an env under impl="warp": MuJoCo Warp through mujoco-mjx's FFI (envs/impls.py).

`WarpPhysics(name, mj_model)` holds what a `SawyerEnv` needs to run its scene on MuJoCo Warp:

- the warp `mjx.Model` (`model`) and the `mjx.Data` every reset starts from (`data0`);
- `step(model, data)`: the env step's physics, `scene.FRAME_SKIP` x `mjx.step` then `mjx.kinematics`,
  as one function that jits and vmaps (vmap: one batch of worlds in one FFI call per substep);
- `kinematics(model, data)`: `mjx.kinematics` for a reset, with the world-static geoms' poses
  refreshed from the env's own `body_pos` (below).

Contact and constraint buffers. MuJoCo Warp preallocates them: contacts in one buffer shared by
every world of a call (`naconmax` contacts in all), constraint rows per world (`njmax`). Both are
sized per scene from upper bounds, never from a guess: `contact_capacity` is the most contacts the
scene's candidate pairs can make in one world (each pair's collider writes at most a fixed number:
a box-box pair 8, a capsule-box pair 2, ...; `MAX_CONTACTS`), `constraint_capacity` the most
constraint rows those contacts, the equality constraints, the joint limits and the friction-loss
dofs can make (an elliptic contact of condim 4: 4 rows; a pyramidal one of condim 3: 4 rows). The
shared contact buffer is sized for the batch when the physics is traced: under `jax.vmap` over B
worlds, `step` gives Warp a buffer of `contact_capacity * B` contacts (a custom vmap rule), so no
batch size has to be chosen in advance. Between calls the state carries only a buffer of
`contact_capacity` (the leading entries of the batch's buffer: `data._impl.contact__*` hold no
per-env contacts under warp; nothing in the envs reads them).

Overflow. Warp counts what it could not store and sets bits in `data._impl.overflow` (per world,
kept until the next reset; its kernels' own printed warnings are turned off, as is the
solver-iteration bit's, which our 4 Newton iterations set routinely). With the bounds above a
buffer cannot overflow in a single vmap over the batch; a nested vmap (`vmap(vmap(step))`) hands
Warp all worlds with the inner vmap's buffer, and any overflow, whatever its cause, stops the run:
every step tests the bits on the device and, in a step where a buffer bit is set, calls back to the
host, which raises `WarpOverflowError` naming the scene, the overflowed buffer and its sizes.
Contacts are never dropped silently. The test is a `lax.cond` whose one branch holds the callback, so
a step that did not overflow pays a one-byte predicate read instead of a host callback (which cost
0.5-1 ms a call on an H100: benchmarks/RESULTS.md §7). $MJX_MAML_WARP_OVERFLOW_CHECK (read when a
`WarpPhysics` is made) is for measuring that, benchmarks only: "step" (the default) as above,
"every-step" the callback at every step whatever the bits (the ungated check, to price the gate),
"off" no check at all.

One call per env step. `mjx.step` on Warp is one FFI call per physics step, so an env step is
`scene.FRAME_SKIP` + 1 calls (the kinematics pass), each a Python callback in Warp's FFI handler that
looks up or captures a CUDA graph for its buffers before it launches. `fused_step` makes the chain one
call ($MJX_MAML_WARP_STEP_CALLS: "substeps", the default, or "fused"; the same kernels in the same
order, bit-for-bit equal states: tests/test_warp_impl.py). $MJX_MAML_WARP_GRAPH_MODE chooses the
graph capture of every call of the scene (`warp.JaxCallableGraphMode`: "warp", mujoco-mjx's default on a
GPU, replays a graph per set of buffer addresses; "jax" would let XLA capture the call in its own
command buffers, which fails on a GPU: MuJoCo Warp's conditional graph nodes cannot be a child graph;
the staged modes copy through fixed buffers; "none"). Both are benchmark switches (read when a
`WarpPhysics` is made, recorded in every benchmark result); measured on an H200 (benchmarks/RESULTS.md
§7), neither pays: the fused step takes 2 % off the union iteration, the staged modes add 12-26 %;
the step's time is in Warp's kernels, not in the calls.

World-static geoms. Warp computes the pose of a geom whose body is welded to the world (not under a
mocap body) once, in `make_data`, and its kinematics skips them (`_geom_local_to_global`). The
envs move fixtures welded to the world per env through `body_pos` (the drawer case, door frames,
button boxes, shelves, ...), so `kinematics` recomputes those geoms' `geom_xpos` (m) and `geom_xmat`
from the env's own body poses at every reset; the steps then keep them, as the fixtures do not move.

XLA's streams. Warp's FFI callback wraps the CUDA stream XLA hands it in a new `wp.Stream` on every call
it has no captured graph for; the wrapper registers the stream in a process-wide table (one entry per
stream, no count) and its `__del__` erases the entry, while capturing a graph looks the stream up there.
A wrapper deleted late (a reference cycle, collected inside another callback) erases the entry that a
newer wrapper of the same stream needs, and the capture fails with "Warp error: unknown stream", the
failure of the mixed ML10 program (ten families' warp calls in one program; benchmarks/RESULTS.md §7:
this is its likely cause, read from Warp's source, not yet confirmed on a GPU).
`keep_external_streams` makes Warp keep one wrapper per (device, stream), registered once and never
erased (XLA's streams live as long as the process); every `WarpPhysics` applies it.

Box-box pairs use MuJoCo Warp's primitive box-box collider (the native CCD path disabled in this
model, `mjDSBL_NATIVECCD`), which writes up to 8 contacts, each with its own depth, as MJX's
JAX box-box collider does (benchmarks/RESULTS.md §4). envs/collision.py's fix of MJX's capsule-box
collider patches MJX's JAX collision table only; Warp has its own colliders (a port of MuJoCo C's).
"""

from __future__ import annotations

import copy
import functools
import os
import types

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx
from mujoco.mjx._src import math as mjx_math

from envs import scene

_G = mujoco.mjtGeom
# The most contacts MuJoCo Warp's primitive collider of a geom-type pair writes (mujoco_warp
# collision_primitive.py; keys sorted by type id). Any other pair goes through its convex (CCD),
# height-field or SDF colliders, which write at most mujoco.mjMAXCONPAIR.
MAX_CONTACTS: dict[tuple[int, int], int] = {
    (_G.mjGEOM_PLANE, _G.mjGEOM_SPHERE): 1,
    (_G.mjGEOM_PLANE, _G.mjGEOM_CAPSULE): 2,
    (_G.mjGEOM_PLANE, _G.mjGEOM_ELLIPSOID): 1,
    (_G.mjGEOM_PLANE, _G.mjGEOM_CYLINDER): 4,
    (_G.mjGEOM_PLANE, _G.mjGEOM_BOX): 8,
    (_G.mjGEOM_PLANE, _G.mjGEOM_MESH): 4,
    (_G.mjGEOM_SPHERE, _G.mjGEOM_SPHERE): 1,
    (_G.mjGEOM_SPHERE, _G.mjGEOM_CAPSULE): 1,
    (_G.mjGEOM_SPHERE, _G.mjGEOM_CYLINDER): 1,
    (_G.mjGEOM_SPHERE, _G.mjGEOM_BOX): 1,
    (_G.mjGEOM_CAPSULE, _G.mjGEOM_CAPSULE): 2,
    (_G.mjGEOM_CAPSULE, _G.mjGEOM_BOX): 2,
    (_G.mjGEOM_BOX, _G.mjGEOM_BOX): 8,  # the primitive collider: this module disables native CCD
}
NATIVE_CCD = False  # box-box through Warp's native CCD (True) or its primitive collider (False, the default)
OVERFLOW_CHECK_VAR = "MJX_MAML_WARP_OVERFLOW_CHECK"  # one of OVERFLOW_CHECKS (module docstring)
OVERFLOW_CHECKS = ("step", "every-step", "off")  # the first is the default
STEP_CALLS_VAR = "MJX_MAML_WARP_STEP_CALLS"  # one of STEP_CALLS (module docstring, "One call per env step")
STEP_CALLS = ("substeps", "fused")  # the first is the default
GRAPH_MODE_VAR = "MJX_MAML_WARP_GRAPH_MODE"  # one of GRAPH_MODES (module docstring, "One call per env step")
GRAPH_MODES = ("default", "warp", "jax", "warp-staged", "warp-staged-ex", "none")  # "default": mujoco-mjx's choice
SWITCHES = (OVERFLOW_CHECK_VAR, STEP_CALLS_VAR, GRAPH_MODE_VAR)  # the benchmark switches, read when a WarpPhysics is made
# Constraint rows of one equality constraint, by mjtEq (a flex constraint: one row per flex edge).
_EQUALITY_ROWS = {mujoco.mjtEq.mjEQ_CONNECT: 3, mujoco.mjtEq.mjEQ_WELD: 6, mujoco.mjtEq.mjEQ_JOINT: 1,
                  mujoco.mjtEq.mjEQ_TENDON: 1, mujoco.mjtEq.mjEQ_DISTANCE: 1}


class WarpOverflowError(RuntimeError):
    """MuJoCo Warp had more contacts or constraint rows than its buffers hold (nothing was dropped
    silently: the step that overflowed raised this)."""


def keep_external_streams(stream_cls: type | None = None, device_name=str) -> None:
    """Makes `warp.Stream(device, cuda_stream=handle)` return one wrapper per (device, handle), kept for the
    process's life, so Warp registers an external (XLA's) stream once and never unregisters it (module
    docstring, "XLA's streams"). Streams Warp creates itself are unchanged. Idempotent.

    Args:
      stream_cls: the class to change (default `warp.Stream`; tests pass a stand-in).
      device_name: maps a `Stream` call's device argument to a key (default: `warp.get_device`'s name).
    """
    if stream_cls is None:
        import warp

        stream_cls, device_name = warp.Stream, lambda device: str(warp.get_device(device))
    if "_mjx_maml_kept" in vars(stream_cls):
        return
    kept: dict[tuple[str, int], object] = {}
    new, init = stream_cls.__new__, stream_cls.__init__

    def key(device, kwargs):
        return device_name(device), int(kwargs["cuda_stream"] or 0)

    def kept_new(cls, device=None, *args, **kwargs):
        if "cuda_stream" in kwargs and key(device, kwargs) in kept:
            return kept[key(device, kwargs)]
        return new(cls)

    def kept_init(self, device=None, *args, **kwargs):
        if "cuda_stream" not in kwargs:
            init(self, device, *args, **kwargs)
        elif kept.get(key(device, kwargs)) is not self:
            init(self, device, *args, **kwargs)
            kept[key(device, kwargs)] = self

    stream_cls.__new__, stream_cls.__init__ = kept_new, kept_init
    stream_cls._mjx_maml_kept = kept


def candidate_pairs(mjm: mujoco.MjModel) -> list[tuple[int, int, int]]:
    """(geom1, geom2, condim) of every pair that may collide: the explicit `<pair>`s and every geom
    pair whose contype/conaffinity match, on bodies not welded together (an over-count: MuJoCo's
    parent and `<exclude>` filters are ignored)."""
    pairs = [(int(mjm.pair_geom1[p]), int(mjm.pair_geom2[p]), int(mjm.pair_dim[p])) for p in range(mjm.npair)]
    weld = mjm.body_weldid[mjm.geom_bodyid]
    for i in range(mjm.ngeom):
        for j in range(i + 1, mjm.ngeom):
            match = (mjm.geom_contype[i] & mjm.geom_conaffinity[j]) or (mjm.geom_contype[j] & mjm.geom_conaffinity[i])
            if match and weld[i] != weld[j]:
                pairs.append((i, j, int(max(mjm.geom_condim[i], mjm.geom_condim[j]))))
    return pairs


def pair_max_contacts(mjm: mujoco.MjModel, geom1: int, geom2: int) -> int:
    """The most contacts MuJoCo Warp makes between two geoms of `mjm` in one world."""
    key = tuple(sorted((int(mjm.geom_type[geom1]), int(mjm.geom_type[geom2]))))
    return MAX_CONTACTS.get(key, mujoco.mjMAXCONPAIR)


def contact_capacity(mjm: mujoco.MjModel) -> int:
    """Upper bound of the contacts of one world of the scene (>= 1)."""
    return max(1, sum(pair_max_contacts(mjm, g1, g2) for g1, g2, _ in candidate_pairs(mjm)))


def _contact_rows(mjm: mujoco.MjModel, condim: int) -> int:
    if mjm.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC:
        return condim
    return 1 if condim == 1 else 2 * (condim - 1)


def constraint_capacity(mjm: mujoco.MjModel) -> int:
    """Upper bound of the constraint rows of one world (>= 1): contacts (`_contact_rows` each, for
    `contact_capacity` contacts), equality constraints, joint and tendon limits (both sides of a
    hinge or slide range may be active) and friction-loss dofs and tendons."""
    rows = sum(pair_max_contacts(mjm, g1, g2) * _contact_rows(mjm, dim) for g1, g2, dim in candidate_pairs(mjm))
    for e in range(mjm.neq):
        kind = mujoco.mjtEq(mjm.eq_type[e])
        rows += mjm.nflexedge if kind == mujoco.mjtEq.mjEQ_FLEX else _EQUALITY_ROWS.get(kind, 6)
    for j in range(mjm.njnt):
        if mjm.jnt_limited[j]:
            rows += 1 if mjm.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL else 2
    rows += 2 * int(np.sum(mjm.tendon_limited)) if mjm.ntendon else 0
    rows += int(np.sum(mjm.dof_frictionloss > 0)) + (int(np.sum(mjm.tendon_frictionloss > 0)) if mjm.ntendon else 0)
    return max(1, rows)


def static_geoms(mjm: mujoco.MjModel) -> np.ndarray:
    """Ids of the geoms whose pose MuJoCo Warp's kinematics never updates: on a body welded to the
    world (`body_weldid` 0) whose root body is not a mocap body."""
    body = mjm.geom_bodyid
    static = (mjm.body_weldid[body] == 0) & (mjm.body_mocapid[mjm.body_rootid[body]] == -1)
    return np.flatnonzero(static).astype(np.int32)


def _env_choice(var: str, choices: tuple[str, ...]) -> str:
    """$var's value, one of `choices` (the first when unset); a ValueError naming both otherwise."""
    value = os.environ.get(var, choices[0])
    if value not in choices:
        raise ValueError(f"${var} must be one of {', '.join(map(repr, choices))}; got {value!r}")
    return value


@functools.cache
def fused_step(frames: int):
    """One env step's physics as ONE MuJoCo Warp FFI call: `frames` x `mujoco_warp.step`, then
    `mujoco_warp.kinematics`, where `mjx.step` makes one call per physics step (and `mjx.kinematics`
    one more). It is mujoco-mjx's own Warp step (`mujoco.mjx.warp.forward.step`: the same marshalling,
    buffers and graph capture) whose shim calls the chain instead of one `mujoco_warp.step`: the shim
    and its caller are rebound to new globals, nothing of mujoco-mjx is copied or changed. Kinematics'
    outputs are a subset of the step's in-out buffers, so every field the chain writes comes back.

    Returns:
      step(model, data) -> data, with mujoco-mjx's vmap rule (one batch of worlds per call).
    """
    from mujoco.mjx.third_party import mujoco_warp
    from mujoco.mjx.warp import ffi, forward

    class Chain:  # stands in for the shim's `mjwarp` module
        @staticmethod
        def step(m, d):
            for _ in range(frames):
                mujoco_warp.step(m, d)
            mujoco_warp.kinematics(m, d)

    def rebound(fn, name, **names):
        new = types.FunctionType(fn.__code__, {**fn.__globals__, **names}, name, fn.__defaults__, fn.__closure__)
        new.__annotations__, new.__kwdefaults__, new.__qualname__ = dict(fn.__annotations__), fn.__kwdefaults__, name
        return new

    shim = ffi.format_args_for_warp(rebound(forward._step_shim.__wrapped__, f"_step{frames}_shim", mjwarp=Chain))
    impl = rebound(forward._step_jax_impl, f"_step{frames}_jax_impl", _step_shim=shim)

    @jax.custom_batching.custom_vmap
    @ffi.marshal_jax_warp_callable
    def step(m, d):
        return impl(m, d)

    @step.def_vmap
    @ffi.marshal_custom_vmap
    def step_vmap(unused_axis_size, is_batched, m, d):
        return step(m, d), is_batched[1]

    return step


def _overflow_types():
    from mujoco.mjx.third_party.mujoco_warp._src.types import OverflowType

    return OverflowType


def buffer_overflow_bits() -> int:
    """The bits of Warp's `overflow` flags that mean a buffer was too small (not the solver's or the
    line search's iteration limit, which cap work, not storage)."""
    kind = _overflow_types()
    return int(kind.ALL & ~(kind.ITERATIONS | kind.LS_ITERATIONS))


@functools.lru_cache(maxsize=None)
def _shared_fields() -> frozenset[str]:
    """mujoco-mjx's DataWarp fields that `jax.vmap` never maps (`DATA_NON_VMAP`); empty without them."""
    try:
        from mujoco.mjx.warp.types import DATA_NON_VMAP
    except ImportError:
        return frozenset()
    return frozenset(DATA_NON_VMAP)


def _shared_name(path) -> str | None:
    """The DataWarp field name of a leaf path (`._impl.<name>`), if it is one Warp shares by all worlds."""
    names = [getattr(key, "name", None) for key in path]
    if len(names) >= 2 and names[-2] == "_impl" and names[-1] in _shared_fields():
        return names[-1]
    return None


def is_shared_leaf(path) -> bool:
    """Whether a leaf (by its path in an `mjx.Data` or in a tree holding one) is one Warp shares by all
    worlds (the contact buffer and its counters), which has no per-env (vmapped) axis."""
    return _shared_name(path) is not None


def with_contact_buffer(data: mjx.Data, naconmax: int) -> mjx.Data:
    """`data` with Warp's shared contact buffer of `naconmax` contacts (new zeros if larger, the leading
    ones if smaller) and its CCD buffer scaled alike."""
    impl = data._impl
    old = impl.naconmax
    if naconmax == old:
        return data
    fields = {}
    for name in ("contact__" + f for f in _CONTACT_FIELDS):
        x = getattr(impl, name)
        if x.shape and x.shape[0] == old:
            fields[name] = jnp.zeros((naconmax,) + x.shape[1:], x.dtype) if naconmax > old else x[:naconmax]
    naccdmax = max(1, min(naconmax, impl.naccdmax * naconmax // old))
    return data.replace(_impl=impl.replace(naconmax=naconmax, naccdmax=naccdmax, **fields))


_CONTACT_FIELDS = ("adhesion", "dim", "dist", "efc_address", "elem", "flex", "frame", "friction", "geom",
                   "geomcollisionid", "includemargin", "pos", "solimp", "solref", "solreffriction", "type",
                   "vert", "worldid")


class WarpPhysics:
    """A scene's MuJoCo Warp model, initial data and physics (see the module docstring).

    Args:
      name: the task family (named in errors).
      mj_model: its compiled scene (`scene.build_model`); left unchanged (Warp gets a copy with native
        CCD disabled).

    Attributes:
      contacts_per_world: `contact_capacity` of the scene; njmax: `constraint_capacity`.
      static_geom_ids: `static_geoms` of the scene.
    """

    def __init__(self, name: str, mj_model: mujoco.MjModel) -> None:
        import warp

        keep_external_streams()
        if warp.config.log_level == warp.LOG_INFO:  # Warp's default: a banner and a line per kernel load, on stdout
            warp.config.log_level = warp.LOG_WARNING
        self.name = name
        mjm = copy.copy(mj_model)
        if not NATIVE_CCD:
            mjm.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_NATIVECCD
        self.contacts_per_world = contact_capacity(mjm)
        self.njmax = constraint_capacity(mjm)
        model = mjx.put_model(mjm, impl="warp")
        # Warp's kernels print a warning per substep and world on any overflow (the solver's 4-iteration
        # cap included); `check_overflow` reports what matters, once.
        options = {"warn_overflow": 0}
        graph_mode = _env_choice(GRAPH_MODE_VAR, GRAPH_MODES)
        if graph_mode != "default":
            options["graph_mode"] = getattr(warp.JaxCallableGraphMode, graph_mode.upper().replace("-", "_"))
        self.model = model.replace(opt=model.opt.replace(_impl=model.opt._impl.replace(**options)))
        self.data0 = mjx.make_data(mjm, impl="warp", naconmax=self.contacts_per_world, njmax=self.njmax)
        self.static_geom_ids = static_geoms(mjm)
        self._geom_pos = np.asarray(mjm.geom_pos[self.static_geom_ids], np.float32)
        self._geom_quat = np.asarray(mjm.geom_quat[self.static_geom_ids], np.float32)
        self._geom_body = np.asarray(mjm.geom_bodyid[self.static_geom_ids], np.int32)
        self._overflow_bits = buffer_overflow_bits()
        self.overflow_check = _env_choice(OVERFLOW_CHECK_VAR, OVERFLOW_CHECKS)
        self.step_calls = _env_choice(STEP_CALLS_VAR, STEP_CALLS)
        self.step = self._batched(fused_step(scene.FRAME_SKIP) if self.step_calls == "fused" else self._substeps)

    # ----------------------------------------------------------------------------- reset
    def refresh_static_geoms(self, data: mjx.Data) -> mjx.Data:
        """`data` with the world-static geoms' `geom_xpos` (m) and `geom_xmat` recomputed from the bodies'
        `xpos`/`xquat` (which Warp's kinematics does update, from the env's `body_pos`)."""
        ids, body = self.static_geom_ids, self._geom_body
        if ids.size == 0:
            return data
        xpos, xquat = data.xpos[body], data.xquat[body]
        pos = xpos + jax.vmap(mjx_math.rotate)(jnp.asarray(self._geom_pos), xquat)
        mat = jax.vmap(lambda q, g: mjx_math.quat_to_mat(mjx_math.quat_mul(q, g)))(xquat, jnp.asarray(self._geom_quat))
        return data.replace(geom_xpos=data.geom_xpos.at[ids].set(pos), geom_xmat=data.geom_xmat.at[ids].set(mat))

    def kinematics(self, model: mjx.Model, data: mjx.Data) -> mjx.Data:
        """`mjx.kinematics` on Warp, then `refresh_static_geoms` (a reset's positions)."""
        return self.refresh_static_geoms(mjx.kinematics(model, data))

    # ----------------------------------------------------------------------------- step
    @staticmethod
    def _substeps(model: mjx.Model, data: mjx.Data) -> mjx.Data:
        data = jax.lax.fori_loop(0, scene.FRAME_SKIP, lambda _, d: mjx.step(model, d), data)
        return mjx.kinematics(model, data)

    def _batched(self, physics):
        """`physics(model, data)` whose vmap gives Warp a contact buffer sized for the batch, and whose
        every call checks Warp's overflow flags."""

        @jax.custom_batching.custom_vmap
        def run(model, data):
            out = physics(model, data)
            self._check(out, worlds=1)
            return out

        @run.def_vmap
        def run_batched(axis_size, in_batched, model, data):
            model_batched, data_batched = in_batched
            # Warp reads and writes every per-world field as one (worlds, ...) array: give each its axis.
            leaves, tree = jax.tree_util.tree_flatten_with_path(data)
            flags = jax.tree.leaves(data_batched)
            leaves = [x if b or is_shared_leaf(p) else jnp.broadcast_to(x, (axis_size,) + jnp.shape(x))
                      for (p, x), b in zip(leaves, flags)]
            data = jax.tree_util.tree_unflatten(tree, leaves)
            per_call = with_contact_buffer(data, self.contacts_per_world * axis_size)
            in_axes = (jax.tree.map(lambda b: 0 if b else None, model_batched), 0)
            out = jax.vmap(physics, in_axes=in_axes)(model, per_call)
            self._check(out, worlds=axis_size)
            out = with_contact_buffer(out, data._impl.naconmax)
            return out, jax.tree_util.tree_map_with_path(lambda p, _: not is_shared_leaf(p), out)

        return run

    # ----------------------------------------------------------------------------- overflow
    def _check(self, data: mjx.Data, worlds: int) -> None:
        """Traces the overflow check of one physics call's output (`overflow_check`, module docstring)."""
        if self.overflow_check == "off":
            return
        impl = data._impl
        sizes = {"naconmax": impl.naconmax, "njmax": impl.njmax, "worlds": worlds}
        report = functools.partial(self.check_overflow, **sizes)
        flags = (impl.overflow, impl.nacon, impl.nefc)
        if self.overflow_check == "every-step":
            jax.debug.callback(report, *flags)
            return
        overflowed = jnp.any((impl.overflow & self._overflow_bits) != 0)
        jax.lax.cond(overflowed, lambda f: jax.debug.callback(report, *f), lambda f: None, flags)

    def check_overflow(self, overflow, nacon, nefc, *, naconmax: int, njmax: int, worlds: int) -> None:
        """Raises `WarpOverflowError` if Warp's `overflow` flags (any shape: per world) show a buffer
        overflow; `nacon` (1,): contacts found in the call; `nefc` (per world): constraint rows."""
        overflow = np.asarray(overflow).reshape(-1)
        bad = overflow & self._overflow_bits
        if not bad.any():
            return
        kind = _overflow_types()
        which = [flag.name.lower() for flag in kind if flag.value and flag.value & self._overflow_bits
                 and (np.bitwise_or.reduce(bad) & flag.value) and flag.name != "ALL"]
        raise WarpOverflowError(
            f"{self.name} (impl='warp'): MuJoCo Warp's buffers overflowed ({', '.join(which)}) in "
            f"{int((bad != 0).sum())} of {overflow.size} envs: {int(np.max(nacon))} contacts found for a "
            f"contact buffer of naconmax {naconmax} ({self.contacts_per_world} per world x {worlds} worlds in "
            f"this call), up to {int(np.max(nefc))} constraint rows per world for njmax {njmax}. The buffers "
            "are sized per scene for one jax.vmap over the batch; vmap the env's step once over all envs "
            "(not vmap of vmap), or report the scene if it overflows there"
        )
