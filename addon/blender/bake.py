"""Baked overlays: the overlay marks as mesh objects in their own collection.

One object per overlay layer shown (``Bounds``, ``Rays``, ``Normals``, ``Disagreements``,
``Markers``). A layer of lines is a mesh whose edges are the segments, with per-vertex
``category`` (its style) and ``radius`` attributes; a Geometry Nodes modifier turns the
edges into tubes of that radius so that renders show them, each style in its own
material. The markers are small icosahedra (``overlays.marker_mesh``), a material per
style; the heat in steps of its ramp. Only datablocks made here are ever changed or
removed: they are tagged with TAG, and a scene's bake and clear act on that scene's
overlays alone (``tags``).
"""

from __future__ import annotations

from dataclasses import replace

import bpy
import numpy as np

from ..outputs.overlays import CATEGORY_NAMES, DEFAULT_CATEGORIES, Overlay, marker_mesh
from .convert import fill_triangles
from .tags import OVERLAY_COLLECTION, TAG, overlay_collection, overlay_objects
from .tags import ours as _ours

NODE_GROUP = "Analytic Raycast Tubes"
PROFILE_RESOLUTION = 6
# At most this many marks of a layer are baked: every one in a style that flags a
# problem, and an even sample of the rest. A Full-HD frame has two million rays and
# normals; as tubes they would be a file of a hundred million vertices that takes
# minutes to open, and show no more than a sample does at that density.
BAKE_LIMIT = 40_000
FLAGGED = {
    "Normals": ("off", "flipped"),
    "Disagreements": ("ray",),
    "Markers": ("analytic hit", "ray_cast hit"),
}  # baked whole, however many


def _collection(scene: bpy.types.Scene) -> bpy.types.Collection:
    """This scene's overlay collection, made (and linked to the scene) if it has none."""
    coll = overlay_collection(scene)
    if coll is None:
        coll = bpy.data.collections.new(OVERLAY_COLLECTION)  # a user's of that name stays
        coll[TAG] = "collection"
        scene.collection.children.link(coll)
    return coll


def _node_group() -> bpy.types.NodeTree:
    """Edges -> tubes of the ``radius`` attribute, material index from ``category``."""
    group = bpy.data.node_groups.get(NODE_GROUP)
    if group is not None and _ours(group):
        return group
    group = bpy.data.node_groups.new(NODE_GROUP, "GeometryNodeTree")
    group[TAG] = "node_group"
    face = group.interface
    face.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    face.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    nodes, links = group.nodes, group.links
    inputs, outputs = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    to_curve = nodes.new("GeometryNodeMeshToCurve")
    set_radius = nodes.new("GeometryNodeSetCurveRadius")
    radius = nodes.new("GeometryNodeInputNamedAttribute")
    radius.data_type = "FLOAT"
    radius.inputs["Name"].default_value = "radius"
    profile = nodes.new("GeometryNodeCurvePrimitiveCircle")
    profile.inputs["Resolution"].default_value = PROFILE_RESOLUTION
    profile.inputs["Radius"].default_value = 1.0
    to_mesh = nodes.new("GeometryNodeCurveToMesh")
    category = nodes.new("GeometryNodeInputNamedAttribute")
    category.data_type = "INT"
    category.inputs["Name"].default_value = "category"
    material = nodes.new("GeometryNodeSetMaterialIndex")
    links.new(inputs.outputs["Geometry"], to_curve.inputs["Mesh"])
    links.new(to_curve.outputs["Curve"], set_radius.inputs["Curve"])
    links.new(radius.outputs["Attribute"], set_radius.inputs["Radius"])
    links.new(set_radius.outputs["Curve"], to_mesh.inputs["Curve"])
    links.new(profile.outputs["Curve"], to_mesh.inputs["Profile Curve"])
    if "Scale" in to_mesh.inputs:  # newer Blenders scale the profile by this, not the radius
        links.new(nodes.new("GeometryNodeInputRadius").outputs[0], to_mesh.inputs["Scale"])
    links.new(to_mesh.outputs["Mesh"], material.inputs["Geometry"])
    links.new(category.outputs["Attribute"], material.inputs["Material Index"])
    links.new(material.outputs["Geometry"], outputs.inputs["Geometry"])
    return group


def _material(kind: str, style: str, color: tuple) -> bpy.types.Material:
    name = f"Analytic Raycast {kind} {style}"
    mat = bpy.data.materials.get(name)
    if mat is None or not _ours(mat):
        mat = bpy.data.materials.new(name)
        mat[TAG] = "material"
    mat.diffuse_color = color  # Workbench and solid view
    tree = getattr(mat, "node_tree", None)
    bsdf = tree.nodes.get("Principled BSDF") if tree is not None else None
    if bsdf is not None:  # EEVEE and Cycles
        bsdf.inputs["Base Color"].default_value = color
    return mat


def _lines_mesh(name: str, lines, style: np.ndarray, scale: float) -> bpy.types.Mesh:
    """Edges start -> end with their style and tube radius on both vertices."""
    k = len(lines)
    mesh = bpy.data.meshes.new(name)
    mesh[TAG] = "mesh"
    co = np.empty((2 * k, 3), np.float32)
    co[0::2], co[1::2] = lines.start, lines.end
    mesh.vertices.add(2 * k)
    mesh.vertices.foreach_set("co", co.ravel())
    mesh.edges.add(k)
    mesh.edges.foreach_set("vertices", np.arange(2 * k, dtype=np.int32))
    attr = mesh.attributes.new("category", "INT", "POINT")
    attr.data.foreach_set("value", np.repeat(style.astype(np.int32), 2))
    attr = mesh.attributes.new("radius", "FLOAT", "POINT")
    attr.data.foreach_set("value", np.repeat((lines.radius * scale).astype(np.float32), 2))
    mesh.update()
    return mesh


def _markers_mesh(name: str, points, style: np.ndarray, scale: float) -> bpy.types.Mesh:
    """Each marker a small icosahedron, its faces in its style's material slot."""
    mesh = bpy.data.meshes.new(name)
    mesh[TAG] = "mesh"
    if len(points):
        sized = replace(points, radius=points.radius * scale)
        verts, tris = marker_mesh(sized)
        fill_triangles(mesh, verts, tris)
        mesh.polygons.foreach_set("material_index", np.repeat(style.astype(np.int32), 20))
        mesh.update(calc_edges=True)
        return mesh
    mesh.update()
    return mesh


def baked_part(kind: str, marks, limit: int = BAKE_LIMIT) -> np.ndarray:
    """Indices of the marks of a layer to bake: all flagged ones; of the others, those
    with the largest values (the worst heat: up to a quarter of the room) and an evenly
    spread sample of the rest, so that at most ``limit`` are baked unless more are
    flagged. Which marks are kept does not depend on their order (a scatter's first
    instances are not favoured over its last)."""
    n = len(marks)
    if n <= limit:
        return np.arange(n)
    codes = [CATEGORY_NAMES[kind].index(c) for c in FLAGGED.get(kind, ())]
    flagged = np.isin(marks.category, codes)
    rest = np.flatnonzero(~flagged)
    room = min(max(limit - int(flagged.sum()), 0), len(rest))
    value = np.asarray(marks.value, dtype=np.float64)[rest]
    valued = np.flatnonzero(np.isfinite(value))
    top = min(room // 4, len(valued))
    worst = valued[np.argsort(-value[valued], kind="stable")[:top]]
    others = np.setdiff1d(np.arange(len(rest)), worst, assume_unique=True)
    spread = others[np.linspace(0, len(others) - 1, room - top).astype(np.int64)]
    return np.sort(np.concatenate([np.flatnonzero(flagged), rest[worst], rest[spread]]))


def remove_baked(scene: bpy.types.Scene) -> int:
    """Delete the scene's baked overlay objects and their meshes; returns how many went."""
    count = 0
    for obj in overlay_objects(scene):
        mesh = obj.data
        bpy.data.objects.remove(obj)
        if mesh is not None and _ours(mesh) and mesh.users == 0:
            bpy.data.meshes.remove(mesh)
        count += 1
    return count


def clear_all(scene: bpy.types.Scene) -> int:
    """Remove the scene's baked overlays, its overlay collection, and what was made for
    them that nothing uses any more."""
    count = remove_baked(scene)
    coll = overlay_collection(scene)
    if coll is not None and not coll.all_objects:
        bpy.data.collections.remove(coll)
    for mat in list(bpy.data.materials):
        if _ours(mat) and mat.users == 0:
            bpy.data.materials.remove(mat)
    group = bpy.data.node_groups.get(NODE_GROUP)
    if group is not None and _ours(group) and group.users == 0:
        bpy.data.node_groups.remove(group)
    return count


def bake(
    scene: bpy.types.Scene,
    overlay: Overlay,
    categories=DEFAULT_CATEGORIES,
    normal_colors: str = "heat",
    scale: float = 1.0,
    limit: int = BAKE_LIMIT,
) -> dict[str, bpy.types.Object]:
    """Write the marks the categories show as one object per layer (``Bounds``, ``Rays``,
    ``Normals``, ``Disagreements``, ``Markers``), replacing the last bake; tubes and
    markers at the overlay's sizes times ``scale``. Of a layer of more than ``limit``
    marks, a sample (``baked_part``); each object's "segments" property says how many of
    how many it holds."""
    remove_baked(scene)
    coll = _collection(scene)
    made = {}
    for kind, marks in overlay.select(categories).items():
        total = len(marks)
        marks = marks.subset(baked_part(kind, marks, limit))
        style, styles = overlay.bake_styles(kind, marks, normal_colors)
        if kind == "Markers":
            mesh = _markers_mesh(kind, marks, style, scale)
        else:
            mesh = _lines_mesh(kind, marks, style, scale)
        obj = bpy.data.objects.new(kind, mesh)
        obj[TAG] = kind
        obj["segments"] = f"{len(marks):,} of {total:,}"
        coll.objects.link(obj)
        for index, (name, color) in enumerate(styles):
            obj.data.materials.append(None)
            slot = obj.material_slots[index]
            # Geometry Nodes output keeps no material list: the object's slots colour it.
            slot.link = "OBJECT"
            slot.material = _material(kind, name, color)
        if kind != "Markers":
            modifier = obj.modifiers.new("Analytic Raycast Tubes", "NODES")
            modifier.node_group = _node_group()
        made[kind] = obj
    return made
