"""``--compare bvh``: Blender's own BVH ray casting over the scene's evaluated meshes, every
ray at once, by the Geometry Nodes Raycast node.

Scene.ray_cast casts one ray a call and, per ray, visits each object's tree. Here the
rays are the points of a temporary mesh (their directions and lengths as attributes); a
temporary node group realizes the objects Scene.ray_cast sees (visible, not ours, their
modifiers evaluated) and every instance the depsgraph yields (``instances``: instanced
collections, Geometry Nodes instances, particles, vertex and face instancing), each
prototype once, placed at each of its instances by a matrix attribute, tags each piece of
geometry with its place, and casts every point in one evaluation, Blender's own BVH over
the realized triangles, in C++ and on every core. Everything temporary is removed
afterwards: the user's data is as it was.

The node works in single precision, in the space of the ray object: that object is put
at the middle of the scene's extent, so that coordinates stay small (a scene 1e5 from the
origin keeps the precision it has near it). Its normals are the realized faces', in the
world: right under any object transform.
"""

from __future__ import annotations

import time
from collections.abc import Generator, Sequence
from contextlib import contextmanager

import bpy
import numpy as np

from ...analytic.rays import Rays
from ...judge.answer import NO_HIT, UNMODELLED, OtherHits
from ..convert import fill_triangles
from ..instances import Inventory
from ..tags import ours
from .instanced import (
    DENSE_PAIRS,
    cast_instances,
    prototype_pairs,
    realizing_costs_more,
)
from .probe import local_normal

# Object types whose evaluated geometry ray_cast hits, and empties that instance geometry.
SURFACES = {"MESH", "CURVE", "SURFACE", "FONT", "META", "CURVES", "POINTCLOUD", "VOLUME"}
NAME = "Analytic Raycast (temporary)"


def targets_of(
    scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer, skip: set | frozenset = frozenset()
) -> list:
    """The objects Scene.ray_cast sees with geometry of their own: visible in the view
    layer, not the add-on's overlays, not among ``skip`` (what the render does not show),
    and with a transform it can invert (it casts in each object's own space: one with a
    NaN or a zero scale is never hit). Their instances come from the depsgraph."""
    out = []
    for obj in scene.objects:
        if ours(obj) or not obj.visible_get(view_layer=view_layer) or obj.name_full in skip:
            continue
        if obj.type in SURFACES:
            m = np.array(obj.matrix_world)
            if np.all(np.isfinite(m)) and abs(np.linalg.det(m[:3, :3])) > 0:
                out.append(obj)
    return out


def _node_group(targets: bpy.types.Collection, prototypes: list[tuple]) -> bpy.types.NodeTree:
    """Points with "dir" and "len" -> the same points with "hit", "pos", "nrm" and "oid":
    the place of what was hit, a target (0..T-1, the collection's children) or one of the
    instances (T + its place in the inventory). ``prototypes`` are (prototype object,
    points object) pairs: a prototype's mesh placed at each point's "xf" matrix, tagged
    with its "iid"."""
    group = _geometry_group()
    nodes, links = group.nodes, group.links

    def store_oid(geometry, value):
        store = nodes.new("GeometryNodeStoreNamedAttribute")
        store.data_type, store.domain = "INT", "INSTANCE"
        store.inputs["Name"].default_value = "oid"
        links.new(geometry, store.inputs["Geometry"])
        links.new(value, store.inputs["Value"])
        return store.outputs[0]

    inputs, outputs = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    info = nodes.new("GeometryNodeCollectionInfo")
    info.inputs["Collection"].default_value = targets
    info.inputs["Separate Children"].default_value = True
    info.transform_space = "RELATIVE"  # into the ray object's space: small coordinates
    tagged = store_oid(info.outputs[0], nodes.new("GeometryNodeInputIndex").outputs[0])
    # Each object's own geometry realized (the child collection and the object are two
    # levels); what its own evaluation instances (a Geometry Nodes modifier's instances)
    # stays instances and is left out here: the depsgraph's instances come below, with
    # the rest.
    top = nodes.new("GeometryNodeRealizeInstances")
    top.inputs["Realize All"].default_value = False
    top.inputs["Depth"].default_value = 2
    links.new(tagged, top.inputs[0])
    parts = nodes.new("GeometryNodeSeparateComponents")
    links.new(top.outputs[0], parts.inputs[0])
    join = nodes.new("GeometryNodeJoinGeometry")
    links.new(parts.outputs["Mesh"], join.inputs[0])
    for proto, points in prototypes:
        at, shape = nodes.new("GeometryNodeObjectInfo"), nodes.new("GeometryNodeObjectInfo")
        at.inputs["Object"].default_value, at.transform_space = points, "ORIGINAL"
        shape.inputs["Object"].default_value, shape.transform_space = proto, "ORIGINAL"
        place = nodes.new("GeometryNodeInstanceOnPoints")
        links.new(at.outputs["Geometry"], place.inputs["Points"])
        links.new(shape.outputs["Geometry"], place.inputs["Instance"])
        move = nodes.new("GeometryNodeSetInstanceTransform")
        links.new(place.outputs[0], move.inputs["Instances"])
        links.new(_named(group, "xf", "FLOAT4X4"), move.inputs["Transform"])
        links.new(store_oid(move.outputs[0], _named(group, "iid", "INT")), join.inputs[0])
    realize = nodes.new("GeometryNodeRealizeInstances")
    links.new(join.outputs[0], realize.inputs[0])
    cast = nodes.new("GeometryNodeRaycast")
    cast.data_type = "INT"
    if hasattr(cast, "mapping"):  # Blender 4.2 and 4.5: a property; later, an input
        cast.mapping = "NEAREST"
    else:
        cast.inputs["Interpolation"].default_value = "Nearest"
    links.new(realize.outputs[0], cast.inputs["Target Geometry"])
    for socket, name, kind in (
        ("Ray Direction", "dir", "FLOAT_VECTOR"),
        ("Ray Length", "len", "FLOAT"),
        ("Attribute", "oid", "INT"),
    ):
        links.new(_named(group, name, kind), cast.inputs[socket])
    outs = (("hit", "BOOLEAN", "Is Hit"), ("pos", "VECTOR", "Hit Position"))
    outs += (("nrm", "VECTOR", "Hit Normal"), ("oid", "INT", "Attribute"))
    links.new(_captured(group, inputs.outputs[0], cast, outs), outputs.inputs[0])
    return group


def _geometry_group() -> bpy.types.NodeTree:
    """A temporary Geometry Nodes group of one geometry in and one out."""
    group = bpy.data.node_groups.new(NAME, "GeometryNodeTree")
    face = group.interface
    face.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    face.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    return group


def _captured(group: bpy.types.NodeTree, points, cast, outs: tuple):
    """The ``points`` geometry with the Raycast node ``cast``'s outputs ``outs`` ((name,
    kind, socket), ...) stored on it by name: one capture of them all, so that the rays
    are cast once for all of them."""
    nodes, links = group.nodes, group.links
    capture = nodes.new("GeometryNodeCaptureAttribute")
    capture.domain = "POINT"
    links.new(points, capture.inputs["Geometry"])
    geometry = capture.outputs["Geometry"]
    kinds = {"BOOLEAN": "BOOLEAN", "VECTOR": "FLOAT_VECTOR", "INT": "INT", "FLOAT": "FLOAT"}
    for name, kind, socket in outs:
        capture.capture_items.new(kind, name)
        links.new(cast.outputs[socket], capture.inputs[name])
        store = nodes.new("GeometryNodeStoreNamedAttribute")
        store.data_type = kinds[kind]
        store.domain = "POINT"
        store.inputs["Name"].default_value = name
        links.new(geometry, store.inputs["Geometry"])
        links.new(capture.outputs[name], store.inputs["Value"])
        geometry = store.outputs["Geometry"]
    return geometry


def _named(group: bpy.types.NodeTree, name: str, kind: str):
    """A Named Attribute node's output."""
    node = group.nodes.new("GeometryNodeInputNamedAttribute")
    node.data_type = kind
    node.inputs["Name"].default_value = name
    return node.outputs["Attribute"]


@contextmanager
def own_space_caster(scene: bpy.types.Scene, view_layer, verts: np.ndarray, tris: np.ndarray):
    """A caster of rays on a prototype's mesh alone, in its own space, for
    ``instanced.cast_instances``: f(o, d, length) of k rays ((k, 3), (k, 3), (k,), the
    length along d / |d|) -> whether each hits, where (k, 3), the face's normal (k, 3)
    and the distance along d / |d| (k,), all k at once by the Raycast node
    (Blender's BVH on the mesh, in C++: 0.3 us a ray here, a BVHTree.ray_cast call from
    Python 3 us). A temporary mesh object of the rays, a node group and the prototype's
    object (not linked to the scene), removed on the way out."""
    made: list = []
    ray_obj = None
    try:
        proto = bpy.data.objects.new(NAME, _mesh_of(verts, tris))
        made += [proto, proto.data]
        group = _geometry_group()
        made.append(group)
        nodes, links = group.nodes, group.links
        inputs, outputs = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
        shape = nodes.new("GeometryNodeObjectInfo")
        shape.inputs["Object"].default_value, shape.transform_space = proto, "ORIGINAL"
        cast = nodes.new("GeometryNodeRaycast")
        links.new(shape.outputs["Geometry"], cast.inputs["Target Geometry"])
        links.new(_named(group, "dir", "FLOAT_VECTOR"), cast.inputs["Ray Direction"])
        links.new(_named(group, "len", "FLOAT"), cast.inputs["Ray Length"])
        outs = (("hit", "BOOLEAN", "Is Hit"), ("pos", "VECTOR", "Hit Position"))
        outs += (("nrm", "VECTOR", "Hit Normal"), ("dist", "FLOAT", "Hit Distance"))
        links.new(_captured(group, inputs.outputs[0], cast, outs), outputs.inputs[0])
        ray_obj = bpy.data.objects.new(NAME, bpy.data.meshes.new(NAME))
        made.append(ray_obj)
        ray_obj.modifiers.new(NAME, "NODES").node_group = group
        scene.collection.objects.link(ray_obj)

        def cast_all(o: np.ndarray, d: np.ndarray, length: np.ndarray) -> tuple:
            k = len(o)
            old, mesh = ray_obj.data, bpy.data.meshes.new(NAME)
            mesh.vertices.add(k)
            mesh.attributes.new("dir", "FLOAT_VECTOR", "POINT")
            mesh.attributes.new("len", "FLOAT", "POINT")
            flat = np.ascontiguousarray(o, dtype=np.float32).ravel()
            mesh.attributes["position"].data.foreach_set("vector", flat)
            flat = np.ascontiguousarray(d, dtype=np.float32).ravel()
            mesh.attributes["dir"].data.foreach_set("vector", flat)
            flat = np.minimum(length, 3.0e38).astype(np.float32)
            mesh.attributes["len"].data.foreach_set("value", flat)
            mesh.update()
            ray_obj.data = mesh
            bpy.data.meshes.remove(old)
            view_layer.depsgraph.update()
            got = ray_obj.evaluated_get(view_layer.depsgraph).data
            return (
                _read(got, "hit", bool, 1),
                _read(got, "pos", np.float32, 3).astype(np.float64),
                _read(got, "nrm", np.float32, 3).astype(np.float64),
                _read(got, "dist", np.float32, 1).astype(np.float64),
            )

        yield cast_all
    finally:
        made = [m for m in made if _alive(m)]
        if ray_obj is not None and _alive(ray_obj):
            made.append(ray_obj.data)  # the mesh of the last cast
        bpy.data.batch_remove(list({id(m): m for m in made}.values()))


@contextmanager
def _temporary(scene: bpy.types.Scene, targets: list, inventory: Inventory, centre: np.ndarray):
    """A collection holding each target in a child collection of its own, an object per
    prototype (its mesh, not linked to the scene) and per prototype a points object of its
    instances' matrices, and an empty ray object linked to the scene; removed with
    everything made for them on the way out, whatever happens (in one batch: removing a
    thousand collections one by one rebuilds the scene's relations each time).

    Collection Info's separate children come sorted by name, and Blender's name order is
    its own (natural, case-folded): children named by zero-padded index keep the targets'
    order under any such rule, so instance i is target i."""
    made: list = []
    ray_obj = None
    try:
        top = bpy.data.collections.new(NAME)
        made.append(top)
        width = len(str(len(targets)))
        for i, obj in enumerate(targets):
            child = bpy.data.collections.new(f"{NAME} {i:0{width}d}")
            made.append(child)
            top.children.link(child)
            child.objects.link(obj)
        ray_obj = bpy.data.objects.new(NAME, bpy.data.meshes.new(NAME))
        made.append(ray_obj)  # its mesh is replaced by each chunk's: removed with it below
        prototypes = []
        for key, members in _by_prototype(inventory).items():
            proto = bpy.data.objects.new(NAME, _mesh_of(*inventory.meshes[key]))
            points = bpy.data.objects.new(NAME, _instance_points(members, len(targets), centre))
            made += [proto, proto.data, points, points.data]
            prototypes.append((proto, points))
        group = _node_group(top, prototypes)
        made.append(group)
        ray_obj.modifiers.new(NAME, "NODES").node_group = group
        scene.collection.objects.link(ray_obj)
        yield ray_obj
    finally:
        # A cast abandoned part-way (its generator collected later, after a file was loaded,
        # say) finds its data-blocks already gone: remove those still there.
        made = [m for m in made if _alive(m)]
        if ray_obj is not None and _alive(ray_obj):
            made.append(ray_obj.data)  # the mesh it holds now (_ray_mesh removed the others)
        bpy.data.batch_remove(list({id(m): m for m in made}.values()))


def _by_prototype(inventory: Inventory) -> dict[int, list[tuple[int, np.ndarray]]]:
    """The readable instances by prototype: (their place in the inventory, their matrix);
    not those of a mesh without a triangle (nothing to hit: an empty mesh a node tree
    passes on, an instanced scatter's own)."""
    out: dict[int, list] = {}
    meshes = inventory.meshes
    for k, inst in enumerate(inventory.instances):
        if inst.key in meshes and len(meshes[inst.key][1]):
            out.setdefault(inst.key, []).append((k, inst.matrix))
    return out


def _mesh_of(verts: np.ndarray, tris: np.ndarray) -> bpy.types.Mesh:
    """A mesh of (V, 3) vertices and (T, 3) triangles, made in bulk."""
    mesh = bpy.data.meshes.new(NAME)
    fill_triangles(mesh, verts, tris)
    mesh.update()
    return mesh


def _instance_points(members: list, offset: int, centre: np.ndarray) -> bpy.types.Mesh:
    """A point per instance: its matrix in the ray object's space ("xf", which Blender
    stores by columns) and its "iid", ``offset`` + its place in the inventory."""
    mesh = bpy.data.meshes.new(NAME)
    mesh.vertices.add(len(members))
    mesh.attributes.new("xf", "FLOAT4X4", "POINT")
    mesh.attributes.new("iid", "INT", "POINT")
    matrices = np.stack([m for _, m in members])
    matrices[:, :3, 3] -= centre  # the ray object stands at the centre
    # Looked up again by name: adding an attribute may move the others' arrays, and a
    # reference taken before then writes where they were.
    values = matrices.transpose(0, 2, 1).astype(np.float32).ravel()
    mesh.attributes["xf"].data.foreach_set("value", values)
    ids = np.array([offset + k for k, _ in members], np.int32)
    mesh.attributes["iid"].data.foreach_set("value", ids)
    return mesh


def _alive(block) -> bool:
    """Whether a data-block is still in bpy.data (a removed one raises on any access)."""
    try:
        return block.name is not None
    except ReferenceError:
        return False


def _ray_mesh(ray_obj, rays: Rays, lo: int, hi: int, centre: np.ndarray, ends) -> bpy.types.Mesh:
    """The ray object's mesh made the points of rays lo..hi: positions from the centre,
    "dir" and "len" (where each ends) as attributes, in single precision."""
    k = hi - lo
    mesh = ray_obj.data
    if len(mesh.vertices) != k:  # a fresh mesh of k points (the last chunk is smaller)
        old, mesh = mesh, bpy.data.meshes.new(NAME)
        mesh.vertices.add(k)
        mesh.attributes.new("dir", "FLOAT_VECTOR", "POINT")
        mesh.attributes.new("len", "FLOAT", "POINT")
        ray_obj.data = mesh
        bpy.data.meshes.remove(old)
    buf = np.empty((k, 3), np.float32)
    o = rays.o if rays.o.shape[1] == 1 else rays.o[:, lo:hi]
    np.subtract(o.T, centre, out=buf, casting="same_kind")
    mesh.attributes["position"].data.foreach_set("vector", buf.ravel())  # not .co: 15x slower
    d = rays.d if rays.d.shape[1] == 1 else rays.d[:, lo:hi]
    buf[:] = d.T
    mesh.attributes["dir"].data.foreach_set("vector", buf.ravel())
    length = np.full(k, 3.0e38, np.float32)
    if ends is not None:
        np.minimum(ends[lo:hi], 3.0e38, out=length, casting="same_kind")
    mesh.attributes["len"].data.foreach_set("value", length)
    mesh.update()
    return mesh


def _read(mesh: bpy.types.Mesh, name: str, kind, width: int) -> np.ndarray:
    attr = mesh.attributes[name]
    out = np.empty(len(mesh.vertices) * width, kind)
    attr.data.foreach_get("vector" if width == 3 else "value", out)
    return out.reshape(-1, 3) if width == 3 else out


def nodes_ray_cast(
    scene: bpy.types.Scene,
    view_layer: bpy.types.ViewLayer,
    rays: Rays,
    modelled: list[str],
    inventory: Inventory | None = None,
    chunk: int | None = None,
    realize: bool | None = None,
) -> Generator[int, None, OtherHits]:
    """Every ray's nearest hit by Blender's BVH ray casting, ``chunk`` rays an evaluation
    (all at once by default); yields the rays done, returns the hits as
    ``ray_cast.iter_scene_ray_cast`` does: an instance is named as the inventory names
    it, and a hit on what is not modelled is UNMODELLED.

    Instances are realized for the Raycast node, or cast on each prototype's mesh in its own
    space (``instanced``) when that takes less time by their triangles and their rays' pairs
    (``realize`` None), or as ``realize`` says."""
    start = time.perf_counter()
    n = len(rays)
    inventory = inventory or Inventory()
    targets = targets_of(scene, view_layer, frozenset(inventory.not_rendered))
    groups = _by_prototype(inventory)
    index = {name: j for j, name in enumerate(modelled)}
    obj = np.full(n, NO_HIT)
    member = np.full(n, -1)  # what was hit: a target's place, or T + an instance's
    point = np.full((n, 3), np.nan)
    normal = np.full((n, 3), np.nan)
    if not targets and not groups:
        yield n
        return OtherHits(obj, [None] * n, point, normal, time.perf_counter() - start)
    count = len(targets)
    kinds = np.array(
        [index.get(t.name_full, UNMODELLED) if t.type == "MESH" else UNMODELLED for t in targets]
        + [index.get(inst.name, UNMODELLED) for inst in inventory.instances],
        dtype=np.int64,
    )
    # The instances' rays, (ray, instance) pairs by prototype, when they are cast here.
    pairs = {}
    framed = rays.grid is not None and not rays.grid.ortho and rays.grid.unit_axes is not None
    if realize is None and not framed and n * len(inventory.instances) > DENSE_PAIRS:
        realize = True  # every pair of these rays and balls would be tested
    if groups and realize is not True:
        matrices = {key: np.stack([m for _, m in members]) for key, members in groups.items()}
        for key in groups:
            pairs[key] = prototype_pairs(rays, inventory.meshes[key][0], matrices[key])
        triangles = sum(len(inventory.meshes[key][1]) * len(m) for key, m in groups.items())
        if realize is None and not realizing_costs_more(
            triangles, sum(len(p[0]) for p in pairs.values())
        ):
            pairs = {}
    realized = Inventory() if pairs else inventory
    if targets or not pairs:
        yield from _realized_cast(
            scene, view_layer, rays, targets, realized, kinds, chunk, (obj, member, point, normal)
        )
    if pairs:
        best = np.full(n, np.inf)
        hit = member >= 0
        best[hit] = np.einsum("ki,ki->k", point[hit] - rays.origins[hit], rays.directions[hit])
        for key, members in groups.items():
            verts, tris = inventory.meshes[key]
            with own_space_caster(scene, view_layer, verts, tris) as cast_all:
                ray, inst, at, nrm = cast_instances(
                    rays, verts, matrices[key], best, cast_all, pairs[key]
                )
            place = count + np.array([k for k, _ in members], np.int64)[inst]
            member[ray], obj[ray], point[ray], normal[ray] = place, kinds[place], at, nrm
        yield n
    names = Names(
        [t.name_full for t in targets] + [inst.name for inst in inventory.instances], member
    )
    on_instance = (member >= count) & (obj == UNMODELLED)
    return OtherHits(obj, names, point, normal, time.perf_counter() - start, on_instance)


def _realized_cast(
    scene, view_layer, rays: Rays, targets: list, inventory: Inventory, kinds, chunk, out
):
    """The Raycast node's pass over the targets and the inventory's instances, realized:
    each ray's hit written into ``out`` (its object, member, point and normal arrays);
    yields the rays done."""
    obj, member, point, normal = out
    n = len(rays)
    instances = [inst for inst in inventory.instances if inst.key in inventory.meshes]
    # The middle of the scene's extent, in single precision as the object's matrix holds it.
    corners = np.array([list(c) for t in targets for c in t.bound_box]).reshape(-1, 3)
    worlds = [np.array(t.matrix_world) for t in targets]
    pts = np.concatenate(
        [corners[8 * i : 8 * i + 8] @ m[:3, :3].T + m[:3, 3] for i, m in enumerate(worlds)]
        + [np.array([inst.matrix[:3, 3] for inst in instances]).reshape(-1, 3)]
    )
    centre = ((pts.min(axis=0) + pts.max(axis=0)) / 2).astype(np.float32).astype(np.float64)
    ends = np.broadcast_to(rays.t_max_at(slice(None)), n) if rays.t_max is not None else None
    with _temporary(scene, targets, inventory, centre) as ray_obj:
        ray_obj.location = centre.tolist()
        step = chunk or n
        for lo in range(0, n, step):
            hi = min(lo + step, n)
            mesh = _ray_mesh(ray_obj, rays, lo, hi, centre, ends)
            depsgraph = view_layer.depsgraph
            depsgraph.update()
            got = ray_obj.evaluated_get(depsgraph).data
            hit = _read(got, "hit", bool, 1)
            where = np.flatnonzero(hit) + lo
            oid = _read(got, "oid", np.int32, 1)[hit]
            obj[where] = kinds[oid]
            member[where] = oid
            point[where] = _read(got, "pos", np.float32, 3)[hit] + centre
            nrm = _read(got, "nrm", np.float32, 3)[hit].astype(np.float64)
            normal[where] = nrm / np.linalg.norm(nrm, axis=1)[:, None]
            del mesh
            yield hi
        matrices = worlds + [inst.matrix for inst in inventory.instances]
        lin = np.array(matrices, dtype=np.float64).reshape(-1, 4, 4)[:, :3, :3]
        mirrored = np.linalg.det(lin) < 0 if len(lin) else np.zeros(0, bool)
        flip = np.zeros(n, bool)
        flip[member >= 0] = mirrored[member[member >= 0]]
        probes = [(t, np.array(t.matrix_world, dtype=np.float64), None) for t in targets] + [
            (
                bpy.data.objects.get(inst.source) if inst.source != inst.instancer else None,
                inst.matrix,
                inventory.meshes.get(inst.key),  # geometry a node tree makes: no object
            )
            for inst in inventory.instances
        ]
        if flip.any() and keeps_winding(view_layer.depsgraph, probes, rays, member, flip, normal):
            normal[flip] *= -1


# Whether this Blender's Realize Instances keeps a mirrored instance's face winding, so that
# its face normals point the other way than the object's own (found once, on a hit).
KEEPS_WINDING: dict[str, bool] = {}


def keeps_winding(depsgraph, probes: list, rays: Rays, member, flip, normal) -> bool:
    """Whether the normals of hits on mirrored geometry (``flip``) point against Blender's
    own face normals: the mesh hit, in its own space (``probes``: per member, the object
    whose mesh it is, the matrix it is placed by, and the prototype's mesh arrays for
    geometry a node tree makes; ``probe.local_normal``), gives a hit's local normal n,
    and its face normal in the world is M^-T n."""
    version = bpy.app.version_string
    if version in KEEPS_WINDING:
        return KEEPS_WINDING[version]
    rows = np.flatnonzero(flip)
    for i in rows[np.linspace(0, len(rows) - 1, min(len(rows), 16)).astype(int)]:
        obj, m, mesh = probes[member[i]]
        inv = np.linalg.inv(m)
        o = inv[:3, :3] @ rays.origins[i] + inv[:3, 3]
        local = local_normal(depsgraph, obj, mesh, o, inv[:3, :3] @ rays.directions[i])
        if local is not None:
            KEEPS_WINDING[version] = bool(normal[i] @ (inv[:3, :3].T @ local) < 0)
            return KEEPS_WINDING[version]
    return False


class Names(Sequence):
    """Each ray's hit object's name (None: no hit), looked up when asked: naming two
    million hits up front would cost more than casting them."""

    def __init__(self, table: list[str], index: np.ndarray):
        self.table, self.index = table, index

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        j = int(self.index[i])
        return self.table[j] if j >= 0 else None
