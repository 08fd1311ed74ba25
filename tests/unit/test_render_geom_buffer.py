"""sim.render.Renderer: the geom buffer sized to the model never drops a geom (a full buffer is redrawn);
without a shadow map it draws the bytes of a plain mujoco.Renderer with shadows off."""

from __future__ import annotations

import numpy as np


def test_renderer_redraws_a_scene_that_fills_its_geom_buffer(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs the full buffer's warning to MUJOCO_LOG.TXT in the working directory
    import mujoco

    from sim.render import Renderer

    xml = "<mujoco><worldbody>" + "".join(
        f'<geom type="box" size="0.1 0.1 0.1" pos="{0.3 * (i % 5) - 0.6} {0.3 * (i // 5) - 0.6} 0"/>' for i in range(25)
    ) + '<camera name="c" pos="0 0 3"/></worldbody></mujoco>'
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with Renderer(model, 64, 48) as a, Renderer(model, 64, 48) as b:
        want_d, want_rgb = a.depth(data, "c"), a.rgb(data, "c")
        b._r.close()
        b._r = mujoco.Renderer(model, height=48, width=64, max_geom=3)  # too small: 25 geoms
        got_d = b.depth(data, "c")
        assert b._r.scene.maxgeom == 10000
        assert got_d.tobytes() == want_d.tobytes() and b.rgb(data, "c").tobytes() == want_rgb.tobytes()


def test_renderer_without_shadow_map_draws_what_mujoco_draws():
    import mujoco

    from sim.render import Renderer

    xml = """<mujoco><visual><quality shadowsize="2048"/></visual><worldbody>
      <light pos="0 0 3" castshadow="true"/><geom type="plane" size="2 2 0.1" rgba="0.8 0.8 0.8 1"/>
      <geom type="sphere" size="0.2" pos="0 0 0.5" rgba="1 0 0 1"/><camera name="c" pos="0.5 -1.5 1.5" xyaxes="1 0 0 0 0.7 0.7"/>
      </worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with Renderer(model, 64, 48) as r:
        got_rgb, got_d = r.rgb(data, "c"), r.depth(data, "c")
    assert model.vis.quality.shadowsize == 2048  # restored
    ref = mujoco.Renderer(model, height=48, width=64)
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = [1, 1, 1, 0, 0, 0]
    opt.sitegroup[:] = 0
    try:
        ref.update_scene(data, camera="c", scene_option=opt)
        for f in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION, mujoco.mjtRndFlag.mjRND_SKYBOX):
            ref.scene.flags[f] = 0
        want_rgb = ref.render().copy()
    finally:
        ref.close()
    assert got_rgb.tobytes() == want_rgb.tobytes()
    assert np.isfinite(got_d).any()
