"""Where the viewport and the render see a scene differently.

The check casts against the scene as the viewport evaluates it: that is what Scene.ray_cast
and the BVH engine see, and Python cannot evaluate a scene for the render. An object whose
modifiers differ between the two, or that only one of them shows, is checked as the
viewport shows it; the report says so (one warning an object), so that hit_mask.png and
a render of the same camera are not expected to agree there. (What the render leaves out
of an instancer, its emitter or its children at their own places, is not checked at all:
``instances.not_rendered``.)
"""

from __future__ import annotations

import bpy

from .engines.bvh import SURFACES
from .recognise import layer_names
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


def rendered_objects(scene: bpy.types.Scene) -> set:
    """The objects in the scene's collections a render shows (none of them, nor any
    collection above them, hidden in renders: the camera icon), as pointers (a library's
    may share names with local ones). One walk of the tree: Object.users_collection costs
    a pass over every collection and the scene's objects, each time."""
    seen, out = set(), set()

    def walk(coll) -> None:
        out.update(o.as_pointer() for o in coll.objects)
        for child in coll.children:
            if not child.hide_render and child.as_pointer() not in seen:
                seen.add(child.as_pointer())
                walk(child)

    walk(scene.collection)
    return out


def renders(obj: bpy.types.Object, shown: set) -> bool:
    """Whether a render shows the object: not hidden in renders itself, and in a
    collection the render shows (``rendered_objects``)."""
    return not obj.hide_render and obj.as_pointer() in shown


def render_differences(
    scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer, compare_with: str
) -> list[str]:
    """Warnings for the objects the render sees otherwise than this check does."""
    out = []
    rendered, in_layer = rendered_objects(scene), layer_names(view_layer)
    for obj in sorted(scene.objects, key=lambda o: o.name_full):
        if ours(obj):
            continue
        name = obj.name_full
        shown = obj.visible_get(view_layer=view_layer)
        if shown and not renders(obj, rendered):
            by = "" if obj.hide_render else " by its collection"
            out.append(
                f"{PREFIX} {name} is hidden in renders{by} but checked (the viewport shows it)"
            )
            continue
        if not shown:  # hidden by its eye or its collection's viewport toggle: renders all the same
            if renders(obj, rendered) and obj.type in SURFACES and name in in_layer:
                out.append(f"{PREFIX} {name} renders but is hidden in the viewport: not checked")
            continue
        changed = modifier_differences(obj)
        if changed:
            out.append(
                f"{PREFIX} {name} is checked as the viewport evaluates it ("
                + "; ".join(changed)
                + ")"
            )
    return out + background_differences(scene)


def background_differences(scene: bpy.types.Scene) -> list[str]:
    """The scene's background set (and the set's own), which the render and the viewport
    show but Blender's ray casting does not see (nor this check)."""
    out, seen, current = [], {scene.as_pointer()}, scene.background_set
    while current is not None and current.as_pointer() not in seen:
        seen.add(current.as_pointer())
        count = sum(1 for o in current.objects if o.type in SURFACES)
        if count:
            out.append(
                f"{PREFIX} the background set {current.name!r} shows {count} objects "
                "with a surface, which Blender's ray casting does not see: not "
                "checked"
            )
        current = current.background_set
    return out
