"""The cone's own cases: a ray through a pointed cone's apex and one along a generator, and
Blender's default cone turned and scaled into its vertices read back."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
from mathutils import Euler, Matrix

from addon.analytic.kinds import Cone
from addon.analytic.rays import make_rays
from addon.analytic.tracer import trace
from addon.blender.recognise import recognise_scene


def test_a_ray_through_the_apex_and_one_along_a_generator():
    cone = Cone.right("c", (0, 0, 0), (0, 0, 2), 1.0, 0.0, capped=True)
    # Down through the apex, the line inside the cone: a hit at the apex, along the axis.
    r = trace(make_rays([(0, 0, 5), (0, 0.2, 5)], [(0, 0, -1), (0, 0.1, -1)]), [cone])
    assert r.hit_t[r.nearest[0]] == 3.0 and r.hit_normal[r.nearest[0]].tolist() == [0, 0, 1]
    assert r.nearest[1] >= 0 and r.hit_t[r.nearest[1]] > 3.0
    # Parallel to a generator (a = 0), into the open base and out through the far side:
    # the side's single root, at (0.5, 0, 1).
    tube = Cone.right("o", (0, 0, 0), (0, 0, 2), 1.0, 0.0, capped=False)
    r = trace(make_rays([(-0.5, 0, -1)], [(0.5, 0, 1)]), [tube])
    assert r.hit_t[r.nearest[0]] == pytest.approx(np.sqrt(5), rel=1e-15)
    np.testing.assert_allclose(r.hit_point[0], [0.5, 0, 1], atol=1e-15)


def test_default_cones_turned_and_scaled_by_mesh_transform(empty_scene):
    """Blender's default cone (32 sides, an NGON base) turned, scaled evenly and moved by
    Mesh.transform, as a new user's scene had it: one fan triangle's single-precision
    normal is up to 0.01 deg off the cap's plane, which at a third of the size is the fit's
    tolerance; the cap's plane is fitted through all its vertices. The first map is that
    scene's cone to the digits it was reported with (refused there: "has vertices beyond
    its ends"); before, some of these were read with an axis 1e-5 of their size off.
    Truth: the map's images of Blender's base centre and apex, a round base of the map's
    scale square to the axis, and every vertex on the fitted surface."""
    rng = np.random.default_rng(11)
    maps = {"cone.00": (0.3223, (-17.017, 3.683, -2.584), (4.2838, 1.2716, 1.4661))}
    for i in range(1, 40):
        maps[f"cone.{i:02d}"] = (
            rng.uniform(0.2, 1.5),
            rng.uniform(-20, 20, 3).tolist(),
            rng.uniform(0, 2 * np.pi, 3).tolist(),
        )
    for name, (size, where, turn) in maps.items():
        bpy.ops.mesh.primitive_cone_add()
        obj = bpy.context.object
        obj.name = name
        m = Matrix.Translation(where) @ Euler(turn).to_matrix().to_4x4() @ Matrix.Scale(size, 4)
        obj.data.transform(m)
        maps[name] = np.array(m)
    bpy.context.view_layer.update()
    found = {o.name: o for o in recognise_scene(empty_scene, bpy.context.evaluated_depsgraph_get())}
    for name, m in maps.items():
        o = found[name]
        assert o.kind == "cone", (name, o.reason)
        p = o.shape.params()
        want = [m[:3, :3] @ (0, 0, z) + m[:3, 3] for z in (-1.0, 1.0)]  # base centre, apex
        np.testing.assert_allclose([p["c1"], p["c2"]], want, atol=1e-5, err_msg=name)
        size = np.linalg.norm(m[:3, 0])  # the base's radius (Blender's is 1)
        a, b = o.shape.axes[:, :2].T
        axis = m[:3, 2] / size
        np.testing.assert_allclose([np.linalg.norm(a), np.linalg.norm(b)], size, rtol=1e-5)
        assert max(abs(a @ b) / size**2, abs(a @ axis) / size, abs(b @ axis) / size) <= 1e-5
        # Round to single precision: reported as the right circular cone it is.
        np.testing.assert_allclose(p["radius1"], size, rtol=1e-5)
        assert p["radius2"] == 0 and p["capped"], (name, p)
        verts = np.array([v.co for v in bpy.data.objects[name].data.vertices])
        gap = o.shape.surface_parts(verts)[0].min(axis=1)
        assert gap.max() <= 1e-5, (name, gap.max())
