"""A Geometry Nodes scatter's instances read as arrays, not one depsgraph instance at a time.

``Depsgraph.object_instances`` hands out an instance at a time: copying 10^6 instances'
matrices and persistent ids out of it takes 2 s. A GeometrySet
(``Object.evaluated_geometry``, Blender 4.5 on; read here from 5.0, see FROM) holds an
instancer's instances as a point cloud: their transforms (one ``foreach_get``) and which
of its references each one instances, 0.35 s for 10^6. The depsgraph's world matrix of an
instance is the instancer's times that transform, in float32 as Blender multiplies 4 x 4
matrices (``product``), so the two are equal bit for bit; the first instances the
depsgraph yields are checked against them all the same.

Read so only when that is the whole story: every instance in the depsgraph comes from a
mesh object's node tree instancing plain meshes, its own or mesh objects' (no collection
or nested instances; no particles, no vertex, face or collection instancing anywhere; no background
set; no instancer the viewport does not evaluate). Anything else, or any difference in
the check, and the caller reads the depsgraph as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import bpy
import numpy as np

from .convert import mesh_arrays
from .tags import ours

# How many of the depsgraph's first instances are checked against the arrays.
CHECKED = 64
# Blender 4.5 has the GeometrySet, but never frees the point cloud its
# instances_pointcloud() makes (22 MB a call at 10^5 instances); 5.0 and 5.3 do.
FROM = (5, 0, 0)


@dataclass
class NodeInstances:
    """One instancer's instances of one mesh, in the order of the instances."""

    instancer: bpy.types.Object  # the original object whose node tree instances them
    source: bpy.types.Object | None  # the object instanced; None: a mesh the tree makes
    key: int  # the instanced mesh's pointer: its prototype
    mesh: tuple[np.ndarray, np.ndarray]  # its mesh_arrays (the mesh lives with the geometry)
    matrices: np.ndarray  # (n, 4, 4) float32, world matrices as the depsgraph's


def product(a: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``a`` (4, 4) times each of ``t`` (n, 4, 4), float32, rounded as Blender's float4x4
    product rounds (SSE2: each column of the product is the columns of ``a`` scaled and
    summed pairwise, (a0 t0j + a1 t1j) + (a2 t2j + a3 t3j)); not the float64 product
    rounded once, which differs in the last bit."""
    a = np.asarray(a, np.float32)
    t = np.asarray(t, np.float32)
    col = a.T  # col[k]: column k of a
    out = np.empty(t.shape, np.float32)
    for j in range(4):
        lo = col[0] * t[:, 0, j, None] + col[1] * t[:, 1, j, None]
        hi = col[2] * t[:, 2, j, None] + col[3] * t[:, 3, j, None]
        out[:, :, j] = lo + hi
    return out


def plain_mesh(ref, depsgraph) -> tuple[bpy.types.Object | None, bpy.types.Mesh] | None:
    """What a reference instances, if it is one mesh and nothing else: (the object
    instanced, or None for a mesh the node tree makes; the mesh the depsgraph yields)."""
    if isinstance(ref, bpy.types.Object):
        obj = ref.original
        if obj.type != "MESH" or obj.instance_type != "NONE" or len(obj.particle_systems):
            return None
        evaluated = obj.evaluated_get(depsgraph)
        if any(m.type == "NODES" for m in obj.modifiers):
            geometry = evaluated.evaluated_geometry()  # held while its point cloud is read
            inner = geometry.instances_pointcloud()
            if inner is not None and len(inner.points):
                return None  # instances of its own, nested in these
        mesh = evaluated.data
        return (obj, mesh) if len(mesh.vertices) else None
    if not isinstance(ref, bpy.types.GeometrySet) or ref.mesh is None:
        return None  # a collection, or nothing
    others = ("pointcloud", "curves", "volume", "grease_pencil")
    if any(getattr(ref, name, None) is not None for name in others):
        return None
    if ref.instances_pointcloud() is not None or not len(ref.mesh.vertices):
        return None
    return None, ref.mesh


def node_instances(scene: bpy.types.Scene, depsgraph) -> list[NodeInstances] | None:
    """Every instance of the depsgraph (not our overlays'), read from the instancers'
    GeometrySets; None where that is not the whole story (see above)."""
    if bpy.app.version < FROM or scene.background_set is not None:
        return None  # (a background set's objects are the depsgraph's too)
    shown = {ob.original for ob in depsgraph.objects}  # what the viewport evaluates
    out: list[NodeInstances] = []
    held = []  # every geometry read, alive to the end: its meshes' pointers are its keys
    firsts: dict = {}  # instancer -> its first CHECKED instances: [(matrix, vertices)]
    for obj in scene.objects:
        if obj.instance_type != "NONE" or len(obj.particle_systems):
            return None  # instances of another kind (also where its instancer is hidden)
        if not any(m.type == "NODES" for m in obj.modifiers):
            continue  # nothing but a node tree makes an object's instances here
        if obj not in shown:
            return None  # hidden, excluded or disabled in the viewport: not evaluated
        ob = obj.evaluated_get(depsgraph)
        geometry = ob.evaluated_geometry()  # its point cloud and meshes live as long as it
        held.append(geometry)
        points = geometry.instances_pointcloud()
        if points is None or not len(points.points):
            continue
        if obj.type != "MESH":
            return None
        if ours(obj):
            continue
        references = geometry.instance_references()
        held.append(references)  # a reference's mesh lives as long as it
        refs = [plain_mesh(ref, depsgraph) for ref in references]
        if not all(refs):
            return None
        n = len(points.points)
        which = np.empty(n, np.int32)
        points.attributes[".reference_index"].data.foreach_get("value", which)
        raw = np.empty(16 * n, np.float32)
        points.attributes["instance_transform"].data.foreach_get("value", raw)
        local = raw.reshape(n, 4, 4).transpose(0, 2, 1)  # stored column by column
        world = product(np.array(ob.matrix_world, np.float32), local)
        # Each reference's instances, in the order first instanced.
        used, first = np.unique(which, return_index=True)
        used = used[np.argsort(first)].tolist()
        made = [refs[r][1].as_pointer() for r in used if refs[r][0] is None]
        if len(set(made)) < len(made):
            return None  # one mesh behind two references: the depsgraph's to tell
        vertices = {}
        for r in used:
            source, mesh = refs[r]
            arrays = mesh_arrays(mesh)
            vertices[r] = len(arrays[0])
            key = mesh.as_pointer()
            out.append(NodeInstances(obj, source, key, arrays, world[which == r]))
        firsts[obj] = [(world[i], vertices[which[i]]) for i in range(min(n, CHECKED))]
    return out if agrees(depsgraph, firsts) else None


def agrees(depsgraph, firsts: dict) -> bool:
    """The depsgraph's first CHECKED instances (all, if fewer) are the arrays' (``firsts``: each
    instancer's first instances read, in their order, as (matrix, vertices)), their
    persistent ids increasing: the same matrices bit for bit, the same number of vertices."""
    seen: dict = {}  # instancer -> (instances met, last persistent id)
    checked = 0
    for inst in depsgraph.object_instances:
        if not inst.is_instance or inst.parent is None or not inst.show_self:
            continue
        instancer = inst.parent.original
        if instancer not in firsts:
            if ours(instancer):
                continue
            return False  # an instance the arrays do not hold
        k, last = seen.get(instancer, (0, None))
        pid = tuple(inst.persistent_id)
        if k >= len(firsts[instancer]) or (last is not None and pid <= last):
            return False
        matrix, vertices = firsts[instancer][k]
        theirs = np.array(inst.matrix_world, np.float32)
        if theirs.tobytes() != matrix.tobytes() or len(inst.object.data.vertices) != vertices:
            return False
        seen[instancer] = (k + 1, pid)
        checked += 1
        if checked >= CHECKED:
            break
    return checked > 0 or not firsts  # (no instances read: the depsgraph yields none)
