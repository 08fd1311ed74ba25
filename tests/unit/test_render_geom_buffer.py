"""sim.render.Renderer: the geom buffer sized to the model never drops a geom (a full buffer is redrawn)."""

from __future__ import annotations


def test_renderer_redraws_a_scene_that_fills_its_geom_buffer():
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
