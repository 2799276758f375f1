"""A policy's episode as a GIF, rendered with ``mujoco.Renderer`` (needs an OpenGL context: ``MUJOCO_GL=egl`` on a
headless GPU machine)."""

from __future__ import annotations

import os
import sys
from typing import Optional, Tuple

import jax
import numpy as np

from mjx_ctrl import models


def _overlay(scene, geom_type, size, pos, mat, rgba) -> None:
    """Appends one geom (``mjtGeom``, size, world position, 3x3 orientation, RGBA) to an ``MjvScene``
    after ``update_scene``; nothing when the scene is full."""
    import mujoco

    if scene.ngeom < scene.maxgeom:
        mujoco.mjv_initGeom(scene.geoms[scene.ngeom], geom_type, np.asarray(size, float), np.asarray(pos, float),
                            np.asarray(mat, float).ravel(), np.asarray(rgba, np.float32))
        scene.ngeom += 1


def _headless_without_backend() -> Optional[str]:
    """Why rendering cannot work here, or None: on Linux without a display, MuJoCo's default GL backend
    (GLFW, ``MUJOCO_GL`` unset) has no context to create (it would print GLFW errors and fail)."""
    gl = os.environ.get("MUJOCO_GL", "").strip().lower()
    if sys.platform.startswith("linux") and gl in ("", "glfw", "enable", "enabled", "on", "true", "1") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no rollout video: no display here; run with MUJOCO_GL=egl (GPU or Mesa EGL) or osmesa to render"
    return None


def render_rollout(env, make_policy, params, episode_length: int, path: str, width: int = 480, height: int = 360,
                   seed: int = 0) -> Tuple[Optional[str], str]:
    """One deterministic episode rendered with ``mujoco.Renderer`` to a GIF (PIL).

    Returns ``(path or None, message)``; never raises (no OpenGL context -> ``(None, reason)``).
    """
    headless = _headless_without_backend()
    if headless:
        return None, headless
    try:
        import mujoco
        from PIL import Image

        renderer = mujoco.Renderer(env.mj_model, height, width)
        cam = mujoco.MjvCamera()  # a free camera on the model's centre, from the front-right, slightly above
        cam.lookat[:] = env.mj_model.stat.center
        cam.distance, cam.azimuth, cam.elevation = 1.4 * float(env.mj_model.stat.extent), 145.0, -25.0
        light = env.mj_model.vis.headlight
        saved_light = (np.array(light.ambient), np.array(light.diffuse))
        light.ambient[:], light.diffuse[:] = 0.45, 0.65  # the shipped models have no lights of their own
    except Exception as e:  # no GL context, no PIL, ...
        return None, f"no rollout video: rendering unavailable ({type(e).__name__}: {e}); try MUJOCO_GL=egl"
    try:
        policy = make_policy(params, deterministic=True)
        reset, step = jax.jit(env.reset), jax.jit(env.step)
        act = jax.jit(lambda o, k: policy(o[None], k)[0][0])
        s = reset(jax.random.PRNGKey(seed))
        target0 = s.pipeline_state.task.get("target_pos")
        if target0 is not None:  # frame the arm and its target
            cam.lookat[:] = 0.5 * (np.asarray(env.mj_model.stat.center) + np.asarray(target0, float))
        # the cube's geom is in collision group 3, which the renderer hides: it is drawn as an overlay
        cube_geom = mujoco.mj_name2id(env.mj_model, mujoco.mjtObj.mjOBJ_GEOM, models.CUBE_GEOM)
        if target0 is None and cube_geom >= 0:  # frame the cube and the space above it (not the whole floor)
            cube_pos = s.pipeline_state.data.xpos[env.mj_model.geom_bodyid[cube_geom]]
            cam.lookat[:] = np.asarray(cube_pos, float) + np.array([0.0, 0.0, 0.25])
            cam.distance, cam.elevation = 1.7, -20.0
        mj_data = mujoco.MjData(env.mj_model)
        frames = []
        key = jax.random.PRNGKey(seed + 1)
        for _ in range(episode_length):
            key, k = jax.random.split(key)
            s = step(s, act(s.obs, k))
            d = s.pipeline_state.data
            mj_data.qpos[:] = np.asarray(d.qpos)
            mj_data.qvel[:] = np.asarray(d.qvel)
            mujoco.mj_forward(env.mj_model, mj_data)
            renderer.update_scene(mj_data, camera=cam)
            target = s.pipeline_state.task.get("target_pos")
            if target is not None:
                _overlay(renderer.scene, mujoco.mjtGeom.mjGEOM_SPHERE, [0.035, 0, 0], target, np.eye(3),
                         [1.0, 0.2, 0.2, 0.8])
            if cube_geom >= 0:
                _overlay(renderer.scene, mujoco.mjtGeom.mjGEOM_BOX, env.mj_model.geom_size[cube_geom],
                         mj_data.geom_xpos[cube_geom], mj_data.geom_xmat[cube_geom], [0.85, 0.15, 0.15, 1.0])
            frames.append(Image.fromarray(renderer.render()))
        frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(1000 * env.dt), loop=0)
        return path, f"wrote rollout video {path} ({len(frames)} frames)"
    except Exception as e:
        return None, f"no rollout video: rendering failed ({type(e).__name__}: {e})"
    finally:
        light.ambient[:], light.diffuse[:] = saved_light
        try:
            renderer.close()
        except Exception:
            pass
