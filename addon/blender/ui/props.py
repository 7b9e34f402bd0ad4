"""The add-on's settings: per scene (the panel) and per object (ray sources)."""

from __future__ import annotations

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from ...outputs.overlays import CATEGORIES


def redraw_viewports(context) -> None:
    """Ask every 3D viewport to draw again (the overlays changed)."""
    for window in getattr(context.window_manager, "windows", []):
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


def _redraw(self, context) -> None:
    redraw_viewports(context)


class AnalyticRaycastSettings(bpy.types.PropertyGroup):
    ray_source: EnumProperty(
        name="Rays",
        items=[
            ("CAMERA", "Camera", "The scene camera's pixels at its render resolution"),
            (
                "VIEW",
                "View",
                "The 3D viewport you are looking through: its view, projection "
                "and size (no camera needed)",
            ),
            ("AUTO", "Auto View", "Orthographic, framing every visible object (no camera needed)"),
            ("FILE", "File", "Rays from a RAYS.json file"),
            ("EMPTIES", "Empties", "Empties marked as ray sources, along their local +Z"),
        ],
        default="CAMERA",
    )
    rays_file: StringProperty(name="Ray File", subtype="FILE_PATH", default="")
    stride: IntProperty(
        name="Stride",
        description="Cast through every k-th pixel in both directions",
        default=8,
        min=1,
        soft_max=64,
    )
    bounds: EnumProperty(
        name="Bounds",
        items=[
            ("tight", "Tight", "Each object's exact extent"),
            ("exercise", "Exercise", "The exercise's formulas: vertices' min/max, end points +- r"),
        ],
        default="tight",
    )
    compare_with: EnumProperty(
        name="Compare",
        description="Blender's own answer on the meshes, compared ray by ray with the analytic one",
        items=[
            ("bvh", "BVH", "Blender's BVH ray casting, every ray at once (fast)"),
            ("ray_cast", "Scene.ray_cast", "Scene.ray_cast itself, one ray a call (slow)"),
            ("none", "None", "No comparison: the analytic pass alone"),
        ],
        default="bvh",
    )
    # What is drawn and baked, one toggle per overlay category (overlays.CATEGORIES).
    show_hits: BoolProperty(
        name="Hits",
        description="Rays that hit, thin, from a little before their hit",
        default=True,
        update=_redraw,
    )
    show_normals: BoolProperty(
        name="Normals",
        description="Normals at the hits, sized to each object",
        default=True,
        update=_redraw,
    )
    show_disagreements: BoolProperty(
        name="Disagreements",
        description="Rays that disagree with ray_cast, with both hits marked (analytic: "
        "white, ray_cast: red)",
        default=True,
        update=_redraw,
    )
    show_heat: BoolProperty(
        name="Heat",
        description="ray_cast's hits coloured by their distance from the exact surface",
        default=True,
        update=_redraw,
    )
    show_misses: BoolProperty(
        name="Misses",
        description="Rays that hit nothing, across the objects",
        default=False,
        update=_redraw,
    )
    show_culled: BoolProperty(
        name="Culled", description="Rays every object's bounds cull", default=False, update=_redraw
    )
    show_bounds: BoolProperty(
        name="Bounds",
        description="Bounding rectangles (sphere outlines for perspective rays)",
        default=False,
        update=_redraw,
    )
    normal_length: FloatProperty(
        name="Normal Length",
        description="Length of drawn normals (0: 30% of each object's size)",
        default=0.0,
        min=0.0,
        subtype="DISTANCE",
        update=_redraw,
    )
    color_mode: EnumProperty(
        name="Normal Colours",
        items=[
            ("HEAT", "Heat", "The angle to ray_cast's normal, on the heat ramp (legend below)"),
            ("AGREEMENT", "Agreement", "Within / beyond tolerance of ray_cast, flipped faces"),
            ("DIRECTION", "Direction", "RGB from the normal's xyz, (n + 1) / 2"),
        ],
        default="HEAT",
        update=_redraw,
    )
    target_gap: FloatProperty(
        name="Target Gap",
        description="The largest gap a mesh may leave to its exact surface (0: no target); "
        "the object properties say what resolution meets it",
        default=0.001,
        min=0.0,
        precision=5,
        subtype="DISTANCE",
    )
    target_normal_deg: FloatProperty(
        name="Target Normal Angle",
        description="The largest angle, in degrees, a face normal may turn from the exact "
        "normals (0: no target)",
        default=1.0,
        min=0.0,
        soft_max=45.0,
    )
    line_width: FloatProperty(name="Line Width", default=2.0, min=1.0, max=10.0, update=_redraw)
    run_id: IntProperty(name="Run", description="Which analysis the viewport draws", default=0)
    summary: StringProperty(name="Last Run", default="")


def shown_categories(settings) -> tuple[str, ...]:
    """The overlay categories the panel's toggles show, in CATEGORIES' order."""
    return tuple(c for c in CATEGORIES if getattr(settings, f"show_{c}"))


def targets(settings) -> dict:
    """The panel's targets for the mesh trade (None where 0: no target)."""
    return {"gap": settings.target_gap or None, "normal_deg": settings.target_normal_deg or None}


class AnalyticRaycastObject(bpy.types.PropertyGroup):
    ray_source: BoolProperty(
        name="Ray Source",
        description="Cast a ray from this Empty along its local +Z",
        default=False,
    )


CLASSES = (AnalyticRaycastSettings, AnalyticRaycastObject)


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.analytic_raycast = bpy.props.PointerProperty(type=AnalyticRaycastSettings)
    bpy.types.Object.analytic_raycast = bpy.props.PointerProperty(type=AnalyticRaycastObject)


def unregister() -> None:
    for owner in (bpy.types.Object, bpy.types.Scene):
        if hasattr(owner, "analytic_raycast"):
            del owner.analytic_raycast
    for cls in reversed(CLASSES):
        if cls.is_registered:
            bpy.utils.unregister_class(cls)
