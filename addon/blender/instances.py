"""The scene's instances, as Blender's depsgraph yields them, and what the render leaves out.

``Depsgraph.object_instances`` yields every instance whatever made it: an instanced
collection, Geometry Nodes (Instance on Points of an object, or of geometry the node tree
makes), a particle system rendering objects or collections, vertex and face instancing.
Each is read here once: its instancer, the object instanced (for geometry a node tree
makes, the instancer itself), its matrix, and its prototype, the evaluated mesh the
instances share (one pointer for all 500 instances of one sphere), read as arrays once.
Scene.ray_cast hits these instances with their own matrices; both engines and the
recogniser take them from here, so that all three name an instance alike:
"Scatter / Sphere #17", numbered in the order of their persistent ids (stable from run to
run for an unchanged file); a mesh a node tree makes is "Scatter / geometry #3", and
where one source gives several meshes (a tree making two, or a scatter object instanced
in a collection: its own mesh and its tree's) they are numbered by first sight
("Place / Scatter geometry 2 #3").

What renders decides what is analysed: an emitter whose Show Emitter is off for renders,
and the children of a vertex or face instancer at their own places, are not in a render;
they are not modelled, and Blender's answer is taken past them (``not_rendered``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import bpy
import numpy as np

from .convert import mesh_arrays
from .node_instances import OWN_AS_INSTANCE, node_instances, visible
from .tags import ours

# Object types whose instances carry a mesh the recogniser can read.
READABLE = {"MESH"}


@dataclass
class Instance:
    """One instance of the scene."""

    name: str  # "Scatter / Sphere #17": its instancer, what it instances, its number
    prototype: str  # "Scatter / Sphere": what the instances of one kind share
    instancer: str  # the full name of the object that instances it
    source: str  # the full name of the object instanced (the instancer's, for its own geometry)
    key: int  # its prototype: the pointer of the evaluated mesh it shares with its kind
    matrix: np.ndarray  # (4, 4) its world matrix (Blender's float32 values, exactly)

    @property
    def flat(self) -> tuple:
        """Its matrix as ``flat_matrix`` gives Blender's (ray_cast returns it so)."""
        return tuple(self.matrix.ravel().tolist())


@dataclass
class Inventory:
    """What the render holds beyond the scene's objects: their instances by prototype,
    the prototypes' meshes (read once), and the objects it does not show."""

    instances: list[Instance] = field(default_factory=list)
    meshes: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    unreadable: dict[int, str] = field(default_factory=dict)  # key -> why it is not read
    not_rendered: dict[str, str] = field(default_factory=dict)  # object name -> why

    def by_matrix(self) -> dict[tuple, int]:
        """Each instance's place in ``instances`` by (source, matrix) as ray_cast returns
        them with a hit; where a mesh and a curve (say) of one source share a matrix (an
        object whose node tree adds a curve, instanced), the mesh's: ray_cast hits meshes."""
        out: dict[tuple, int] = {}
        for k, inst in enumerate(self.instances):
            at = (inst.source, inst.flat)
            held = out.get(at)  # the last one met wins, unless it is no mesh and that was
            if (
                held is None
                or inst.key in self.meshes
                or self.instances[held].key not in self.meshes
            ):
                out[at] = k
        return out


def flat_matrix(matrix) -> tuple:
    """A mathutils Matrix as a hashable tuple of its 16 float32 values."""
    return tuple(float(x) for row in matrix for x in row)


def matrix_values(matrices: list) -> np.ndarray:
    """(n, 4, 4) float64 of mathutils Matrices, all at once: their float32 storage joined
    where a Matrix lends it as a buffer (Blender 5.0: column by column, checked on the
    first), else their values row by row (np.array on the Matrix objects costs three
    times as much). 10^6 matrices: 0.03 s against 0.9 s."""
    if not matrices:
        return np.zeros((0, 4, 4))
    try:
        raw = np.frombuffer(b"".join(matrices), np.float32)
    except (TypeError, BufferError):
        raw = None
    if raw is not None and raw.size == 16 * len(matrices):
        out = raw.reshape(-1, 4, 4).transpose(0, 2, 1).astype(np.float64)
        if out[0].tolist() == [list(row) for row in matrices[0]]:
            return out
    rows = itertools.chain.from_iterable(itertools.chain.from_iterable(matrices))
    return np.fromiter(rows, np.float64, 16 * len(matrices)).reshape(-1, 4, 4)


def not_rendered(scene: bpy.types.Scene) -> dict[str, str]:
    """The objects the viewport (and so Scene.ray_cast) shows where a render does not:
    emitters and instancers whose Show Instancer is off for renders, and a vertex or
    face instancer's children at their own places."""
    out = {}
    for obj in scene.objects:
        instancing = obj.particle_systems or obj.instance_type in ("VERTS", "FACES")
        if instancing and not obj.show_instancer_for_render:
            out[obj.name_full] = (
                "not rendered: its Show Instancer (Show Emitter) is off for renders"
            )
        if obj.instance_type in ("VERTS", "FACES"):
            for child in obj.children:
                out.setdefault(
                    child.name_full,
                    f"not rendered at its own place: it renders as {obj.name_full}'s instances",
                )
    return out


def scene_instances(scene: bpy.types.Scene, depsgraph, arrays: bool = True) -> Inventory:
    """Every instance the depsgraph yields (not our overlays'), with its prototype's mesh
    read once; instances of other object types are listed as unreadable prototypes. A
    scatter's node tree's instances are read as arrays where that is the whole story
    (``node_instances``; ``arrays`` False: never), else one depsgraph instance at a time."""
    inventory = Inventory(not_rendered=not_rendered(scene))
    read = node_instances(scene, depsgraph) if arrays else None
    if read is None:
        groups, made = depsgraph_groups(depsgraph, inventory)
    else:  # every instance a node tree's, of its own meshes or of mesh objects
        groups, made = {}, {}
        for group in read:
            name = group.instancer.name_full
            source = name if group.source is None else group.source.name_full
            inventory.meshes.setdefault(group.key, group.mesh)
            made.setdefault((name, source), []).append(group.key)
            by_id = np.lexsort(group.ids.T[::-1])  # persistent ids' order, as below
            groups[(name, source, group.key)] = group.matrices[by_id].astype(np.float64)
    for (instancer, source, key), matrices in sorted(groups.items(), key=lambda kv: kv[0][:2]):
        # Geometry its node tree makes is "geometry"; where one source gives several meshes
        # (those, or a scatter instanced in a collection: its own and its tree's), they
        # are numbered by first sight.
        shapes = made[(instancer, source)]
        what = "geometry" if source == instancer else source
        if len(shapes) > 1:
            what = f"{'' if source == instancer else source + ' '}geometry {shapes.index(key) + 1}"
        prototype = f"{instancer} / {what}"
        inventory.instances += [
            Instance(f"{prototype} #{k}", prototype, instancer, source, key, matrix)
            for k, matrix in enumerate(matrices)
        ]
    return inventory


def depsgraph_groups(depsgraph, inventory: Inventory) -> tuple[dict, dict]:
    """The depsgraph's instances one at a time: (instancer, source, key) -> their world
    matrices (n, 4, 4) in the order of their persistent ids, and (instancer, source) ->
    its meshes (keys) in the order first met; the prototypes' meshes go into
    ``inventory`` (or why they are not read)."""
    groups: dict[tuple, list] = {}  # (instancer, source, key) -> [(persistent id, matrix)]
    made: dict[tuple, list[int]] = {}  # (instancer, source) -> its meshes, in order met
    # What an instancer (by its evaluated object) and an instanced object (by its
    # original and its data) give every instance: read once, not once an instance (10^6
    # in a scatter). The depsgraph yields every instance of geometry through one
    # temporary object, so the object itself is no key.
    instancers: dict = {}  # evaluated instancer -> (name, ours, own type's surface)
    sources: dict = {}  # (instancer, original, data pointer) -> [name, own surface?, group]
    for inst in depsgraph.object_instances:
        if not inst.is_instance:
            continue
        parent = inst.parent
        if parent is None or not inst.show_self:
            continue
        of = instancers.get(parent)
        if of is None:
            instancer = parent.original
            of = instancers[parent] = (
                instancer.name_full,
                ours(instancer) or not visible(instancer, depsgraph),
                instancer.type in OWN_AS_INSTANCE,
                instancer,
            )
        name, skip, own_type, instancer = of
        if skip:
            continue
        obj = inst.object
        data = obj.data
        key = data.as_pointer() if data is not None else id(obj)
        original = obj.original
        seen = sources.get((parent, original, key))
        if seen is None:
            source = original.name_full if original is not None else obj.name_full
            seen = sources[(parent, original, key)] = [source, own_type and source == name, None]
        source, own, members = seen
        if own and inst.matrix_world == instancer.matrix_world:
            continue  # a curve's or a text's own surface, which the depsgraph yields so
        if members is None:  # the first instance kept of this source: its prototype
            if key not in inventory.meshes and key not in inventory.unreadable:
                if obj.type in READABLE:
                    inventory.meshes[key] = mesh_arrays(data)
                else:
                    inventory.unreadable[key] = f"an instance of a {obj.type.lower()} object"
            if key not in made.setdefault((name, source), []):
                made[(name, source)].append(key)
            members = seen[2] = groups.setdefault((name, source, key), [])
        members.append((tuple(inst.persistent_id), inst.matrix_world.copy()))
    for members in groups.values():
        members.sort(key=lambda m: m[0])
    matrices = {key: matrix_values([m for _, m in members]) for key, members in groups.items()}
    return matrices, made
