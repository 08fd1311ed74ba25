"""Off-screen rendering (EGL on CPU via Mesa, or a GPU) of RGB, depth and segmentation.

Set ``MUJOCO_GL=egl`` before importing mujoco (the CLI and test set-up do). Shadows, reflections
and multisampling are off: they cost most of the frame time and carry no geometric information.
One renderer per worker process; call :meth:`Renderer.close` (or use it as a context manager).
"""

from __future__ import annotations

import mujoco
import numpy as np


class Renderer:
    """Renders a named camera of a model at a fixed resolution.

    Depth is MuJoCo's linearised z-depth (metres along the optical axis), float32; pixels that
    hit nothing hold the far-plane distance and are returned as NaN.
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int):
        model.vis.quality.offsamples = 0
        # The scene's geom buffer sized to the model (mujoco.Renderer's default, 10000, costs ~22 ms
        # to allocate, a quarter of a renderer's set-up, and Table 3 builds one per capture); a
        # scene that fills it is rendered again with the default (_update), so nothing is dropped.
        self._model = model
        self.width, self.height = width, height
        self._r = self._make(max(1000, 4 * model.ngeom + 500))
        self._far = float(model.vis.map.zfar * model.stat.extent)
        self._opt = mujoco.MjvOption()
        # Terrain/props (0, 1) and robot visuals (2); hide collision proxies (3) and sites.
        self._opt.geomgroup[:] = [1, 1, 1, 0, 0, 0]
        self._opt.sitegroup[:] = 0

    def _make(self, max_geom: int) -> mujoco.Renderer:
        """A mujoco.Renderer without a shadow map: shadows are never drawn here (``_update``), and
        the map's 4096^2 texture is 50 of the ~65 ms of CPU an MjrContext takes to make. The
        model's ``shadowsize`` is restored at once (the context is made in the constructor)."""
        q = self._model.vis.quality
        size = int(q.shadowsize)
        q.shadowsize = 0
        try:
            return mujoco.Renderer(self._model, height=self.height, width=self.width, max_geom=max_geom)
        finally:
            q.shadowsize = size

    def _update(self, data: mujoco.MjData, camera: str | int) -> None:
        self._r.update_scene(data, camera=camera, scene_option=self._opt)
        if self._r.scene.ngeom >= self._r.scene.maxgeom and self._r.scene.maxgeom < 10000:
            depth, seg = self._r._depth_rendering, self._r._segmentation_rendering
            self._r.close()
            self._r = self._make(10000)
            if depth:
                self._r.enable_depth_rendering()
            if seg:
                self._r.enable_segmentation_rendering()
            self._r.update_scene(data, camera=camera, scene_option=self._opt)
        flags = self._r.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0

    def rgb(self, data: mujoco.MjData, camera: str | int) -> np.ndarray:
        """(H, W, 3) uint8, row 0 at the top of the image."""
        self._r.disable_depth_rendering()
        self._r.disable_segmentation_rendering()
        self._update(data, camera)
        return self._r.render().copy()

    def depth(self, data: mujoco.MjData, camera: str | int) -> np.ndarray:
        """(H, W) float32 z-depth in metres; NaN where the ray hit nothing."""
        self._r.disable_segmentation_rendering()
        self._r.enable_depth_rendering()
        self._update(data, camera)
        d = self._r.render()
        d = np.where(d >= 0.999 * self._far, np.float32(np.nan), d).astype(np.float32, copy=False)
        self._r.disable_depth_rendering()
        return d

    def segmentation(self, data: mujoco.MjData, camera: str | int) -> np.ndarray:
        """(H, W) int32 geom id per pixel, -1 where no geom was hit."""
        self._r.disable_depth_rendering()
        self._r.enable_segmentation_rendering()
        self._update(data, camera)
        seg = self._r.render()
        self._r.disable_segmentation_rendering()
        ids = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
        return ids.astype(np.int32)

    def close(self) -> None:
        if self._r is not None:
            self._r.close()
            self._r = None

    def __enter__(self) -> "Renderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
