"""Where the viewport and the render see a scene differently.

The check casts against the scene as the viewport evaluates it: that is what Scene.ray_cast
and the BVH engine see, and Python cannot evaluate a scene for the render. An object whose
modifiers differ between the two, or that only one of them shows, is checked as the
viewport shows it; the report says so (one warning an object), so that hit_mask.png and
a render of the same camera are not expected to agree there.
"""

from __future__ import annotations

import bpy

from .raycast_nodes import SURFACES
from .tags import ours

PREFIX = "viewport and render differ:"
# Modifier settings with a viewport and a render value.
LEVELS = (("levels", "render_levels"), ("quality", "render_quality"))


def modifier_differences(obj: bpy.types.Object) -> list[str]:
    """The object's modifiers the render evaluates otherwise than the viewport."""
    out = []
    for mod in getattr(obj, "modifiers", ()):
        if mod.show_viewport != mod.show_render:
            out.append(f"{mod.name} {'on' if mod.show_render else 'off'} in renders only")
            continue
        for view, render in LEVELS:
            if hasattr(mod, view) and hasattr(mod, render):
                a, b = getattr(mod, view), getattr(mod, render)
                if a != b:
                    out.append(f"{mod.name} {view} {a} in the viewport, {b} in renders")
    return out


def render_differences(
    scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer, compare_with: str
) -> list[str]:
    """Warnings for the objects the render sees otherwise than this check does."""
    out = []
    for obj in sorted(scene.objects, key=lambda o: o.name):
        if ours(obj):
            continue
        shown = obj.visible_get(view_layer=view_layer)
        if shown and obj.hide_render:
            out.append(f"{PREFIX} {obj.name} is hidden in renders but checked (the viewport "
                       "shows it)")  # fmt: skip
            continue
        if not shown:  # hidden by its eye or its collection's viewport toggle: renders all the same
            rendered = not obj.hide_render and not any(c.hide_render for c in obj.users_collection)
            if rendered and obj.type in SURFACES and obj.name in view_layer.objects:
                out.append(f"{PREFIX} {obj.name} renders but is hidden in the viewport: not "
                           "checked")  # fmt: skip
            continue
        changed = modifier_differences(obj)
        if changed:
            out.append(f"{PREFIX} {obj.name} is checked as the viewport evaluates it ("
                       + "; ".join(changed) + ")")  # fmt: skip
        if obj.instance_type in ("VERTS", "FACES") and obj.children:
            out += instancer_differences(obj, view_layer, compare_with)
    return out


def instancer_differences(obj: bpy.types.Object, view_layer: bpy.types.ViewLayer,
                          compare_with: str) -> list[str]:  # fmt: skip
    """An object instancing its children on its vertices or faces: the instances (which
    the bvh engine does not see), the instancer itself when it is not rendered, and its
    children at their own places, which render only as its instances."""
    out = []
    if compare_with == "bvh":
        out.append(f"{PREFIX} {obj.name} instances its children on its "
                   f"{obj.instance_type.lower()}, which the bvh engine does not see "
                   "(--compare ray_cast does)")  # fmt: skip
    if obj.type in SURFACES and not obj.show_instancer_for_render:
        out.append(f"{PREFIX} {obj.name} is not rendered (its Show Instancer for Render is "
                   "off) but is checked: Blender's ray casting hits it")  # fmt: skip
    for child in sorted(obj.children, key=lambda o: o.name):
        if child.type in SURFACES and child.visible_get(view_layer=view_layer):
            out.append(f"{PREFIX} {child.name} renders only as {obj.name}'s instances, not "
                       "at its own place, where it is checked")  # fmt: skip
    return out
