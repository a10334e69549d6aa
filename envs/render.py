"""`render`: RGB frames of env states with MuJoCo's offscreen renderer (`mujoco.Renderer`), on the host.

    states = ...                                      # a State stack, e.g. (T,) or (T, B) from lax.scan
    frames = envs.render(env, states, camera="corner", width=320, height=240)   # (T, B, 240, 320, 3) uint8

Each state is put into an `mujoco.MjData` of (a copy of) the family's `env.mj_model`: its qpos, qvel,
mocap pose and its own fixture placements `info["body_pos"]` (drawers, buttons, ... are moved per env
through the model's `body_pos`, see `SawyerEnv.reset`), then `mj_forward` and one render. The
cameras are Meta-World's (`envs.scene.CAMERAS`; "corner" is the usual one, though its pose renders
upside down, in Meta-World too) plus "default", MuJoCo's free camera framing the whole model. Like
Meta-World's `goal` site, a green 2 cm sphere marks the task's goal `info["episode"]["target_pos"]`
(drawn into the frame only: the MJX scene has no goal site). The scene is the MJX one
(docs/metaworld.md §1): the arm's links carry no geoms, so the gripper is drawn without the arm.

OpenGL: MuJoCo picks its backend from MUJOCO_GL when `mujoco` is imported (the `envs` import does
that) and creates the context when a Renderer is made. `render` keeps a MUJOCO_GL that is set
(whenever it was set) and otherwise sets MUJOCO_GL=egl, which renders headless without a display or
GPU (osmesa needs libOSMesa, which the project's machines lack); if mujoco was imported under another
choice it re-runs mujoco's backend selection (`mujoco.rendering.classic.gl_context`) before the
first context (`select_gl_backend`).
"""

from __future__ import annotations

import copy
import importlib
import os
from typing import Any

import mujoco
import numpy as np

from envs.sawyer import SawyerEnv
from envs.vector import VectorEnv

DEFAULT_CAMERA = "corner"
FREE_CAMERA = "default"  # MuJoCo's free camera (mjv_defaultFreeCamera), as Meta-World's renderer without a camera name
MAX_SIZE = 4096  # pixels per side; the offscreen framebuffer is sized to each request
DEFAULT_GL = "egl"
# Meta-World draws its `goal` site at the task's target_pos: a 2 cm sphere (its colour varies by task).
GOAL_RADIUS = 0.02  # m
GOAL_RGBA = np.array([0.0, 0.8, 0.0, 1.0], np.float32)


def select_gl_backend() -> str:
    """Makes `mujoco.Renderer` use MUJOCO_GL, setting it to "egl" where it is unset; returns the backend.

    MuJoCo reads MUJOCO_GL once, when `mujoco` is imported, so setting it afterwards alone has no
    effect; where mujoco's choice differs from MUJOCO_GL's value, its selection module is reloaded
    (Renderer looks the context class up there each time it is made). Call it before the process
    creates its first OpenGL context: a failed context of another backend can leave the process
    unable to create any.
    """
    backend = os.environ.setdefault("MUJOCO_GL", DEFAULT_GL)
    from mujoco.rendering.classic import gl_context

    if getattr(gl_context, "_MUJOCO_GL", None) != backend.lower().strip():
        importlib.reload(gl_context)
    return backend


def cameras(env: SawyerEnv | VectorEnv) -> tuple[str, ...]:
    """The camera names `render` accepts for `env`: its model's cameras (every family's, for a
    VectorEnv), then "default" (the free camera)."""
    models = [e.mj_model for e in env.envs] if isinstance(env, VectorEnv) else [_family_env(env).mj_model]
    names = [models[0].camera(i).name for i in range(models[0].ncam)]
    return (*[name for name in names if all(_camera_id(m, name) >= 0 for m in models)], FREE_CAMERA)


def _camera_id(model: mujoco.MjModel, name: str) -> int:
    return -1 if name == FREE_CAMERA else mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)


def _family_env(env: Any) -> SawyerEnv:
    if not isinstance(env, SawyerEnv):
        raise TypeError(f"envs.render renders an envs.sawyer.SawyerEnv (envs.make) or an envs.VectorEnv; got {type(env).__name__}")
    return env


class NoGLContext(RuntimeError):
    """No OpenGL context could be created for `mujoco.Renderer` (the message names MUJOCO_GL)."""


def check_view(env: SawyerEnv | VectorEnv, camera: str, width: int, height: int) -> None:
    """Checks `render`'s camera and size for `env` without rendering.

    Raises:
      ValueError: an unknown camera (listing `cameras(env)`), or a width / height that is not an
        integer in [1, MAX_SIZE].
      TypeError: an env `render` cannot draw.
    """
    for name, value in (("width", width), ("height", height)):
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or not 1 <= value <= MAX_SIZE:
            raise ValueError(f"{name} must be an integer number of pixels in [1, {MAX_SIZE}]; got {value!r}")
    allowed = cameras(env)
    if camera not in allowed:
        raise ValueError(f"unknown camera {camera!r}; allowed: {', '.join(allowed)}")


def render(
    env: SawyerEnv | VectorEnv,
    states: Any,
    camera: str = DEFAULT_CAMERA,
    width: int = 480,
    height: int = 480,
    goal: bool = True,
) -> np.ndarray:
    """RGB frames of a batch of env states, with any leading axes.

    Args:
      env: a family env (`envs.make(name)`, an `envs.sawyer.SawyerEnv`) or an `envs.VectorEnv`.
      states: for a family env, an `envs.State` whose leaves carry leading axes L (none for one
        state; e.g. (T,) or (T, B) from `jax.lax.scan` / `jax.vmap`): `data.qpos` (*L, nq) (metres,
        radians; free joints' quaternions), `data.qvel` (*L, nv), `data.mocap_pos` (*L, 1, 3) (metres),
        `data.mocap_quat` (*L, 1, 4), `info["body_pos"]` (*L, nbody, 3) (metres, relative to each
        body's parent) and, with `goal`, `info["episode"]["target_pos"]` (*L, 3) (metres). For a
        VectorEnv, its State (`obs` (*L, B, 39)) whose `data` holds each family's State with leaves
        (*L, group_size, ...), family-major as the VectorEnv lays them out. JAX or NumPy arrays
        (copied to the host).
      camera: one of `cameras(env)`: Meta-World's "topview", "corner" (default), "corner2",
        "corner3", "behindGripper", "gripperPOV", or "default" (MuJoCo's free camera).
      width, height: image size in pixels, each in [1, MAX_SIZE].
      goal: draw the goal marker (GOAL_RADIUS, GOAL_RGBA) at each state's target_pos.

    Returns:
      (*L, height, width, 3) uint8 RGB frames; for a VectorEnv (*L, B, height, width, 3), env b of
      the batch at index b (the VectorEnv's order).

    Raises:
      ValueError: an unknown camera or a bad size (naming the value and what is allowed), or states
        without the layout above (naming the entry and the shapes found and expected).
      TypeError: an env of another kind.
      NoGLContext: if no OpenGL context can be created (naming MUJOCO_GL).
    """
    check_view(env, camera, width, height)
    if isinstance(env, VectorEnv):
        families = getattr(states, "data", None)
        if not isinstance(families, tuple) or len(families) != len(env.envs):
            raise ValueError(f"a VectorEnv state holds one State per family in .data ({len(env.envs)} for "
                             f"{', '.join(env.family_names)}); got .data of type {type(families).__name__}")
        frames = [_render_family(e, s, camera, width, height, goal, env.group_size) for e, s in zip(env.envs, families)]
        return np.concatenate(frames, axis=-4)
    return _render_family(_family_env(env), states, camera, width, height, goal)


def _state_arrays(env: SawyerEnv, state: Any, goal: bool, group_size: int | None) -> tuple[tuple[int, ...], dict[str, np.ndarray]]:
    """The leading axes L and the arrays `render` reads, each checked against the model."""
    model = env.mj_model
    expected = {"qpos": (model.nq,), "qvel": (model.nv,), "mocap_pos": (model.nmocap, 3),
                "mocap_quat": (model.nmocap, 4), "body_pos": (model.nbody, 3)} | ({"target_pos": (3,)} if goal else {})
    data, info = getattr(state, "data", None), getattr(state, "info", None)
    try:
        found = {name: np.asarray(getattr(data, name)) for name in ("qpos", "qvel", "mocap_pos", "mocap_quat")}
        found["body_pos"] = np.asarray(info["body_pos"])
        if goal:
            found["target_pos"] = np.asarray(info["episode"]["target_pos"])
    except (AttributeError, KeyError, TypeError) as err:
        raise ValueError(f"states of {env.name} must be an envs.State with data.qpos/qvel/mocap_pos/mocap_quat, "
                         f"info['body_pos'] and (for the goal marker) info['episode']['target_pos'], as SawyerEnv.reset/step "
                         f"return them; got {type(state).__name__} ({err!r})") from err
    lead = found["qpos"].shape[: found["qpos"].ndim - 1]
    for name, tail in expected.items():
        shape = found[name].shape
        if shape != lead + tail:
            raise ValueError(f"{env.name} state's {name} has shape {shape}; expected (*leading, {', '.join(map(str, tail))}) "
                             f"with the leading axes {lead} of its qpos")
    if group_size is not None and lead[-1:] != (group_size,):
        raise ValueError(f"{env.name}'s states in the VectorEnv have leading axes {lead}; expected (..., {group_size}) "
                         "(its group_size envs last)")
    return lead, found


def _add_goal(scene: mujoco.MjvScene, pos: np.ndarray) -> None:
    """Appends the goal marker at `pos` (3,) to the scene's geoms (if it has room)."""
    if scene.ngeom < scene.maxgeom:
        mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE, np.array([GOAL_RADIUS, 0.0, 0.0]),
                            pos.astype(np.float64), np.eye(3).ravel(), GOAL_RGBA)
        scene.ngeom += 1


def _render_family(env: SawyerEnv, state: Any, camera: str, width: int, height: int, goal: bool,
                   group_size: int | None = None) -> np.ndarray:
    lead, arrays = _state_arrays(env, state, goal, group_size)
    model = copy.deepcopy(env.mj_model)  # body_pos is written per state; the env's model stays as it is
    model.vis.global_.offwidth, model.vis.global_.offheight = width, height
    # The shadow map dominates software (CPU) GL: MuJoCo's default 4096^2 takes ~35 ms a 320 x 240 frame
    # on a 2-core CPU, 1024^2 ~8 ms. A map of the power of two >= twice the frame's larger side looks the same.
    model.vis.quality.shadowsize = min(model.vis.quality.shadowsize, 1 << (2 * max(width, height) - 1).bit_length())
    data = mujoco.MjData(model)
    frames = np.zeros((*lead, height, width, 3), np.uint8)
    backend = select_gl_backend()
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as err:  # mujoco raises FatalError, ImportError or RuntimeError depending on the backend
        raise NoGLContext(f"no OpenGL context with MUJOCO_GL={backend} ({type(err).__name__}: {err}); "
                           "headless machines need MUJOCO_GL=egl (libEGL) or a display for glfw") from err
    with renderer:
        cam = _camera_id(model, camera)
        for index in np.ndindex(*lead):
            data.qpos[:], data.qvel[:] = arrays["qpos"][index], arrays["qvel"][index]
            data.mocap_pos[:], data.mocap_quat[:] = arrays["mocap_pos"][index], arrays["mocap_quat"][index]
            model.body_pos[:] = arrays["body_pos"][index]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=cam)
            if goal:
                _add_goal(renderer.scene, arrays["target_pos"][index])
            frames[index] = renderer.render()
    return frames
