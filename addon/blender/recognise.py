"""Read a scene's objects as analytic primitives, or say why an object is not one."""

from __future__ import annotations

import bpy

from ..analytic.model import SceneObject
from ..analytic.recognise.mesh import Recognition
from ..analytic.recognise.meshes import Share, recognise_alike, recognise_mesh
from .convert import evaluated_arrays, matrix_array, shares_its_mesh
from .tags import ours

# Object types that carry no surface Blender's ray_cast could hit: not listed at all.
NOT_GEOMETRY = {"CAMERA", "LIGHT", "LIGHT_PROBE", "SPEAKER"}


def scene_object(obj: bpy.types.Object, found: Recognition) -> SceneObject:
    """The analysis's view of an object from what its mesh was recognised as."""
    reason = found.reason
    modifiers = [m.name for m in obj.modifiers if m.show_viewport]
    if reason and modifiers:
        reason = f"{reason}; changed by modifiers: {', '.join(modifiers)}"
    shape = found.shape.renamed(obj.name_full) if found.shape is not None else None
    detail = found.detail
    if obj.library is not None and shape is not None:
        detail = {**(detail or {}), "library": obj.library.filepath}
    return SceneObject(obj.name_full, shape, reason, found.deviation, detail)


def recognise_object(obj: bpy.types.Object, depsgraph, cache: dict | None = None) -> SceneObject:
    """The primitive an object's evaluated mesh forms under its world matrix."""
    if obj.type != "MESH":
        what = "an empty has no surface" if obj.type == "EMPTY" else f"a {obj.type.lower()} object"
        return SceneObject(obj.name_full, None, f"{what}: only mesh objects are read")
    verts, tris = evaluated_arrays(obj, depsgraph)
    matrix = matrix_array(obj.evaluated_get(depsgraph).matrix_world)
    return scene_object(obj, recognise_mesh(verts, tris, matrix, cache))


def layer_names(view_layer: bpy.types.ViewLayer) -> set[str]:
    """The full names of the view layer's objects (a name lookup in its list is linear; and
    just after the BVH engine's temporaries are removed the list may still hold their
    places, as None, until the layer is next updated)."""
    return {o.name_full for o in view_layer.objects if o is not None}


def not_seen(obj: bpy.types.Object, view_layer, in_layer: set[str] | None = None) -> str | None:
    """Why Blender's ray_cast does not see ``obj`` (so neither do we), or None if it does.
    ``in_layer``: the names of the view layer's objects, when the caller has them."""
    if obj.name_full not in (layer_names(view_layer) if in_layer is None else in_layer):
        return "excluded from the view layer: not analysed (ray_cast does not see it either)"
    if not obj.visible_get(view_layer=view_layer):
        return "hidden in the viewport: not analysed (ray_cast does not see it either)"
    return None


def recognise_scene(
    scene: bpy.types.Scene, depsgraph, view_layer=None, share: Share | None = None
) -> list[SceneObject]:
    """Every object of the scene but cameras, lights and our overlays, in name order:
    recognised, or with the reason it is not analysed.

    Each mesh is read once, and the meshes are recognised together (``recognise_alike``):
    the objects sharing one unchanged (linked duplicates), and meshes that are affine
    copies of another (the same primitive added again, its transform applied), are
    recognised once and mapped."""
    view_layer = view_layer or scene.view_layers[0]
    in_layer = layer_names(view_layer)
    out: list[SceneObject | None] = []
    users: dict = {}  # mesh datablock, or an object with its own evaluated mesh -> [(at, obj)]
    for obj in sorted(scene.objects, key=lambda o: o.name_full):
        if obj.type in NOT_GEOMETRY or ours(obj):  # our overlays are not the scene
            continue
        hidden = not_seen(obj, view_layer, in_layer)
        if hidden:
            out.append(SceneObject(obj.name_full, None, hidden))
        elif obj.type == "EMPTY" and obj.instance_type == "COLLECTION" and obj.instance_collection:
            out.append(
                SceneObject(
                    obj.name_full,
                    None,
                    (
                        f"instances collection {obj.instance_collection.name!r}: instanced "
                        "geometry is not analysed (ray_cast hits on it count as occluded)"
                    ),
                )
            )
        elif obj.type == "MESH":
            users.setdefault(obj.data if shares_its_mesh(obj) else obj, []).append((len(out), obj))
            out.append(None)
        else:
            out.append(recognise_object(obj, depsgraph))
    groups = list(users.values())
    meshes = []
    for shared in groups:
        verts, tris = evaluated_arrays(shared[0][1], depsgraph)
        matrices = [matrix_array(obj.evaluated_get(depsgraph).matrix_world) for _, obj in shared]
        meshes.append((verts, tris, matrices))
    for shared, found in zip(groups, recognise_alike(meshes, {}, share), strict=True):
        for (at, obj), each in zip(shared, found, strict=True):
            out[at] = scene_object(obj, each)
    return out
