"""A Geometry Nodes scatter's instances read as arrays, not one depsgraph instance at a time.

``Depsgraph.object_instances`` hands out an instance at a time: copying 10^6 instances'
matrices and persistent ids out of it takes 2 s. A GeometrySet
(``Object.evaluated_geometry``, Blender 4.5 on; read here from 5.0, see FROM) holds an
instancer's instances as a point cloud: their transforms (one ``foreach_get``), their ids
and which of its references each one instances, 0.35 s for 10^6. The depsgraph's world
matrix of an instance is the instancer's times that transform, in float32 as Blender
multiplies 4 x 4 matrices (``product``), so the two are equal bit for bit; its persistent
id is the instance's id (the "id" attribute Distribute Points on Faces writes, else its
index), deepest level first. The first instances the depsgraph yields are checked
against the arrays all the same.

Read so only when that is the whole story: every instance in the depsgraph comes from a
mesh object's node tree instancing meshes it makes or mesh objects, or a GeometrySet of
nothing but instances of those (Object Info "As Instance"); no curve, point cloud or
volume component anywhere in a node tree's output; no particles, no vertex, face or
collection instancing, no background set, no instancer the viewport does not evaluate,
no two instances sharing an id. Anything else, or any difference in the check, and the
caller reads the depsgraph as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import bpy
import numpy as np

from .convert import mesh_arrays
from .tags import ours

# Object types whose own evaluated surface the depsgraph yields as an instance of
# themselves (at their own matrix): that is the object, not an instance of it.
OWN_AS_INSTANCE = {"CURVE", "SURFACE", "FONT", "META"}
# How many of the depsgraph's first instances are checked against the arrays.
CHECKED = 64
# Blender 4.5 has the GeometrySet, but never frees the point cloud its
# instances_pointcloud() makes (22 MB a call at 10^5 instances); 5.0 and 5.3 do.
FROM = (5, 0, 0)
OTHERS = ("pointcloud", "curves", "volume", "grease_pencil")  # components but a mesh
UNSET, DEPTH = 2**31 - 1, 8  # a persistent id's unused places (INT_MAX), its places


@dataclass
class NodeInstances:
    """One instancer's instances of one mesh (and source), in the depsgraph's order."""

    instancer: bpy.types.Object  # the original object whose node tree instances them
    source: bpy.types.Object | None  # the object instanced; None: a mesh the tree makes
    key: int  # the instanced mesh's pointer: its prototype
    mesh: tuple[np.ndarray, np.ndarray]  # its mesh_arrays (the mesh lives with the geometry)
    matrices: np.ndarray  # (n, 4, 4) float32, world matrices as the depsgraph's
    ids: np.ndarray  # (n, DEPTH) their persistent ids
    places: np.ndarray  # (n, 2) their places in the depsgraph's order (outer, inner)


def product(a: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``a`` (4, 4), or one per matrix (n, 4, 4), times each of ``t`` (n, 4, 4), float32,
    rounded as Blender's float4x4 product rounds (SSE2: each column of the product is the
    columns of ``a`` scaled and summed pairwise, (a0 t0j + a1 t1j) + (a2 t2j + a3 t3j));
    not the float64 product rounded once, which differs in the last bit."""
    a = np.asarray(a, np.float32)
    t = np.asarray(t, np.float32)
    col = [a[..., :, k] for k in range(4)]  # the columns of a: (4,) or (n, 4)
    out = np.empty(t.shape, np.float32)
    for j in range(4):
        lo = col[0] * t[:, 0, j, None] + col[1] * t[:, 1, j, None]
        hi = col[2] * t[:, 2, j, None] + col[3] * t[:, 3, j, None]
        out[:, :, j] = lo + hi
    return out


def visible(instancer: bpy.types.Object, depsgraph) -> bool:
    """Whether Scene.ray_cast sees an instancer's instances: not where its collection is
    hidden in the view layer (the eye), although the depsgraph still yields them."""
    return instancer.visible_get(view_layer=depsgraph.view_layer)


def other_components(geometry) -> bool:
    """A GeometrySet holds something but a mesh and instances (the depsgraph yields each
    as an instance of its own)."""
    return any(getattr(geometry, name, None) is not None for name in OTHERS)


def leaf(ref, depsgraph, held: list) -> tuple[bpy.types.Object | None, bpy.types.Mesh] | None:
    """What a reference instances, if it is one mesh and nothing else: (the object
    instanced, or None for a mesh the node tree makes; the mesh the depsgraph yields)."""
    if isinstance(ref, bpy.types.Object):
        obj = ref.original
        if obj.type != "MESH" or obj.instance_type != "NONE" or len(obj.particle_systems):
            return None
        evaluated = obj.evaluated_get(depsgraph)
        if any(m.type == "NODES" for m in obj.modifiers):
            geometry = evaluated.evaluated_geometry()
            held.append(geometry)
            inner = geometry.instances_pointcloud()
            if other_components(geometry) or (inner is not None and len(inner.points)):
                return None  # instances of its own, nested in these
        mesh = evaluated.data
        return (obj, mesh) if len(mesh.vertices) else None
    if not isinstance(ref, bpy.types.GeometrySet) or ref.mesh is None or other_components(ref):
        return None  # a collection, or nothing
    if ref.instances_pointcloud() is not None or not len(ref.mesh.vertices):
        return None
    return None, ref.mesh


@dataclass
class Level:
    """A point cloud of instances, in their order: which reference each instances, its
    transform (n, 4, 4) float32, and its id (Blender's almost-unique ids: the "id"
    attribute where all are distinct, else the index)."""

    which: np.ndarray
    local: np.ndarray
    ids: np.ndarray


def level(points) -> Level | None:
    """``points``' instances; None where their ids are not all distinct (Blender draws
    new ones at random for those)."""
    n = len(points.points)
    which = np.empty(n, np.int32)
    points.attributes[".reference_index"].data.foreach_get("value", which)
    raw = np.empty(16 * n, np.float32)
    points.attributes["instance_transform"].data.foreach_get("value", raw)
    ids = np.arange(n, dtype=np.int64)
    if "id" in points.attributes:
        given = np.empty(n, np.int32)
        points.attributes["id"].data.foreach_get("value", given)
        if len(np.unique(given)) < n:
            return None
        ids = given.astype(np.int64)
    return Level(which, raw.reshape(n, 4, 4).transpose(0, 2, 1), ids)  # stored by columns


def persistent_ids(*places: np.ndarray) -> np.ndarray:
    """(n, DEPTH) persistent ids from their places, the deepest level's first. A mesh a
    tree makes is a component of its reference: a level of its own, number 0."""
    out = np.full((len(places[0]), DEPTH), UNSET, np.int64)
    for k, place in enumerate(places):
        out[:, k] = place
    return out


def instancer_parts(obj, geometry, points, depsgraph, held: list) -> list[tuple] | None:
    """An instancer's instances, a reference at a time: (source, mesh, world matrices,
    persistent ids, places in the depsgraph's order). None where a reference is not a
    mesh, a mesh object, or a GeometrySet of nothing but instances of those."""
    top = level(points)
    if top is None:
        return None
    world = product(np.array(obj.evaluated_get(depsgraph).matrix_world, np.float32), top.local)
    references = geometry.instance_references()
    held.append(references)  # a reference's mesh lives as long as the list
    parts = []
    made: dict[int, int] = {}  # a made mesh's pointer -> the reference that makes it
    for r, ref in enumerate(references):
        at = np.flatnonzero(top.which == r)
        if not len(at):
            continue
        found = leaf(ref, depsgraph, held)
        if found is not None:
            if found[0] is None and made.setdefault(found[1].as_pointer(), r) != r:
                return None  # one mesh behind two references: the depsgraph's to tell
            component = [] if found[0] is not None else [np.zeros(len(at), np.int64)]
            ids = persistent_ids(*component, top.ids[at])
            places = np.stack([at, np.zeros(len(at), np.int64)], axis=1)
            parts.append((*found, world[at], ids, places))
            continue
        inner_points = (
            ref.instances_pointcloud() if isinstance(ref, bpy.types.GeometrySet) else None
        )
        if inner_points is None or ref.mesh is not None or other_components(ref):
            return None
        inner = level(inner_points)
        if inner is None:
            return None
        inner_refs = ref.instance_references()
        held.append(inner_refs)
        for q, inner_ref in enumerate(inner_refs):
            got = np.flatnonzero(inner.which == q)
            found = leaf(inner_ref, depsgraph, held) if len(got) else None
            if found is None or found[0] is None:
                if len(got):
                    return None  # (a made mesh two levels down: left to the depsgraph)
                continue
            outer, place = np.repeat(at, len(got)), np.tile(got, len(at))
            matrices = product(world[outer], inner.local[place])
            ids = persistent_ids(inner.ids[place], top.ids[outer])
            parts.append((*found, matrices, ids, np.stack([outer, place], axis=1)))
    return parts


def node_instances(scene: bpy.types.Scene, depsgraph) -> list[NodeInstances] | None:
    """Every instance of the depsgraph (not our overlays'), read from the instancers'
    GeometrySets, a group per instancer, source and mesh in the order first met; None
    where that is not the whole story (see above)."""
    if bpy.app.version < FROM or scene.background_set is not None:
        return None  # (a background set's objects are the depsgraph's too)
    shown = {ob.original for ob in depsgraph.objects}  # what the viewport evaluates
    out: list[NodeInstances] = []
    held = []  # every geometry read, alive to the end: its meshes' pointers are its keys
    firsts: dict = {}  # instancer -> its first CHECKED instances: [(matrix, id, vertices)]
    hidden: set = set()  # instancers whose instances are left out
    for obj in scene.objects:
        if obj.instance_type != "NONE" or len(obj.particle_systems):
            return None  # instances of another kind (also where its instancer is hidden)
        if not any(m.type == "NODES" for m in obj.modifiers):
            continue  # nothing but a node tree makes an object's instances here
        if obj not in shown:
            return None  # hidden, excluded or disabled in the viewport: not evaluated
        if ours(obj) or not visible(obj, depsgraph):
            hidden.add(obj)  # its instances are not the scene's (as the depsgraph read)
            continue
        geometry = obj.evaluated_get(depsgraph).evaluated_geometry()
        held.append(geometry)  # its point cloud and meshes live as long as it
        if obj.type != "MESH" or other_components(geometry):
            return None  # a curve's, a point cloud's ... surfaces come as instances too
        points = geometry.instances_pointcloud()
        if points is None or not len(points.points):
            continue
        parts = instancer_parts(obj, geometry, points, depsgraph, held)
        if parts is None:
            return None
        groups: dict = {}  # (source, mesh pointer) -> [mesh, [part ...]]
        for source, mesh, *arrays in parts:
            groups.setdefault((source, mesh.as_pointer()), [mesh, []])[1].append(arrays)
        mine = []
        for (source, key), (mesh, pieces) in groups.items():
            matrices, ids, places = (np.concatenate(p) for p in zip(*pieces, strict=True))
            order = np.lexsort((places[:, 1], places[:, 0]))
            mine.append(
                NodeInstances(
                    obj, source, key, mesh_arrays(mesh), matrices[order], ids[order], places[order]
                )
            )
        mine.sort(key=lambda g: tuple(g.places[0].tolist()))  # by first sight
        out += mine
        firsts[obj] = first_instances(mine)
    return out if agrees(depsgraph, firsts, hidden) else None


def first_instances(groups: list[NodeInstances]) -> list[tuple]:
    """The first CHECKED of an instancer's instances in the depsgraph's order, each as
    (matrix, persistent id, vertices)."""
    rows = []
    for g in groups:
        for k in range(min(CHECKED, len(g.matrices))):
            row = (tuple(g.places[k].tolist()), g.matrices[k], tuple(g.ids[k].tolist()))
            rows.append((*row, len(g.mesh[0])))
    rows.sort(key=lambda row: row[0])
    return [row[1:] for row in rows[:CHECKED]]


def agrees(depsgraph, firsts: dict, hidden: set = frozenset()) -> bool:
    """The depsgraph's first CHECKED instances (all, if fewer) are the arrays'
    (``firsts``: each instancer's first instances, in the depsgraph's order, as (matrix,
    persistent id, vertices)): the same matrices bit for bit, the same ids and number of
    vertices. A curve's or a text's own surface, which the depsgraph yields as an
    instance of itself, is passed as the depsgraph read passes it, and so are the
    instances of ``hidden`` instancers."""
    seen: dict = {}  # instancer -> instances met
    checked = 0
    for inst in depsgraph.object_instances:
        if not inst.is_instance or inst.parent is None or not inst.show_self:
            continue
        instancer, obj = inst.parent.original, inst.object
        if instancer not in firsts:
            if instancer in hidden or ours(instancer):
                continue
            own = instancer.type in OWN_AS_INSTANCE and obj.original == instancer
            if own and inst.matrix_world == instancer.matrix_world:
                continue
            return False  # an instance the arrays do not hold
        k = seen.get(instancer, 0)
        if k >= len(firsts[instancer]):
            return False
        matrix, ids, vertices = firsts[instancer][k]
        if obj.type != "MESH" or tuple(inst.persistent_id) != ids:
            return False
        theirs = np.array(inst.matrix_world, np.float32)
        if theirs.tobytes() != matrix.tobytes() or len(obj.data.vertices) != vertices:
            return False
        seen[instancer] = k + 1
        checked += 1
        if checked >= CHECKED:
            break
    return checked > 0 or not firsts  # (no instances read: the depsgraph yields none)
