"""Read a scene's objects as analytic primitives, or say why an object is not one."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace

import bpy
import numpy as np

from ..analytic.model import SceneObject
from ..analytic.recognise.defects import describe, fill, holes, inward_faces, reoriented
from ..analytic.recognise.mesh import Recognition
from ..analytic.recognise.meshes import Share, recognise_alike, recognise_mesh
from ..analytic.recognise.parts import split
from .convert import evaluated_arrays, matrix_array, shares_its_mesh
from .instances import Instance, Inventory, scene_instances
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


@dataclass
class Piece:
    """One mesh recognised under several matrices: an object's (or one part of it), the
    objects sharing it, or a prototype's instances; ``owners`` per matrix, each the
    object or the instance it belongs to."""

    verts: np.ndarray  # (V, 3) in the mesh's own space
    tris: np.ndarray  # (T, 3)
    matrices: np.ndarray  # (n, 4, 4), a row per owner
    owners: list
    part: int = 0  # its number among the mesh's separate parts (1, 2 ...), 0 for the whole
    parts: int = 1
    loose: int = 0  # vertices of the mesh no face uses (left out)


def pieces_of(verts, tris, matrices: np.ndarray, owners: list) -> list[Piece]:
    """The mesh as the pieces it is recognised as: itself, or each of its separate parts."""
    split_up, loose = split(verts, tris)
    if len(split_up) <= 1:
        v, t = split_up[0] if split_up else (verts[:0], tris[:0])
        return [Piece(v, t, matrices, owners, 0, 1, loose)]
    n = len(split_up)
    return [
        Piece(v, t, matrices, owners, k + 1, n, loose if k == 0 else 0)
        for k, (v, t) in enumerate(split_up)
    ]


def recognise_scene(
    scene: bpy.types.Scene,
    depsgraph,
    view_layer=None,
    share: Share | None = None,
    inventory: Inventory | None = None,
    memo: dict | None = None,
) -> list[SceneObject]:
    """Every object of the scene but cameras, lights and our overlays, in name order, then
    every instance (``inventory``: the scene's, read from the depsgraph when not given),
    by prototype: recognised, or with the reason it is not analysed. A mesh of several
    separate parts is recognised part by part ("Cubes [part 2]"); vertices no face uses
    are left out (and counted); a mesh with a hole or faces turned inward has those as
    its defects.

    Each mesh is read once, and the meshes are recognised together (``recognise_alike``):
    the objects sharing one unchanged (linked duplicates), a prototype's instances, and
    meshes that are affine copies of another (the same primitive added again, its
    transform applied), are recognised once and mapped. ``memo`` (kept by the caller
    across the frames of one file) holds what was recognised at earlier frames: a mesh
    unchanged under an unchanged matrix is not recognised again; its "again" is the list
    of the objects that were (their mesh or their matrix changed)."""
    view_layer = view_layer or scene.view_layers[0]
    inventory = inventory if inventory is not None else scene_instances(scene, depsgraph)
    in_layer = layer_names(view_layer)
    out: list = []
    users: dict = {}  # mesh datablock, or an object with its own evaluated mesh -> [(at, obj)]
    for obj in sorted(scene.objects, key=lambda o: o.name_full):
        if obj.type in NOT_GEOMETRY or ours(obj):  # our overlays are not the scene
            continue
        hidden = not_seen(obj, view_layer, in_layer) or inventory.not_rendered.get(obj.name_full)
        if hidden:
            out.append(SceneObject(obj.name_full, None, hidden))
        elif obj.type == "EMPTY" and obj.instance_type == "COLLECTION" and obj.instance_collection:
            continue  # no surface of its own: its instances are listed as such
        elif obj.type == "MESH":
            users.setdefault(obj.data if shares_its_mesh(obj) else obj, []).append((len(out), obj))
            out.append(None)
        else:
            out.append(recognise_object(obj, depsgraph))
    instancers = {inst.instancer for inst in inventory.instances}
    pieces: list[Piece] = []
    for shared in users.values():
        verts, tris = evaluated_arrays(shared[0][1], depsgraph)
        if not len(tris) and all(obj.name_full in instancers for _, obj in shared):
            continue  # only instances of its own: they stand for it
        matrices = np.array(
            [matrix_array(obj.evaluated_get(depsgraph).matrix_world) for _, obj in shared]
        ).reshape(-1, 4, 4)
        pieces += pieces_of(verts, tris, matrices, [obj for _, obj in shared])
    # Then the instances, a prototype's at once: its mesh under each instance's matrix.
    prototypes: dict[int, list] = {}
    for inst in inventory.instances:
        prototypes.setdefault(inst.key, []).append(inst)
    for key, members in prototypes.items():
        if key in inventory.meshes:
            matrices = np.array([i.matrix for i in members]).reshape(-1, 4, 4)
            pieces += pieces_of(*inventory.meshes[key], matrices, members)
        else:
            out += [SceneObject(i.name, None, inventory.unreadable[key]) for i in members]
    found = recognised(pieces, share, memo)
    slots = {id(obj): at for shared in users.values() for at, obj in shared}
    parted: dict[int, list] = {}
    # The primitives an instance has taken under its own name: placed for it alone, they
    # are renamed where they are (10^6 copies cost seconds); one met again (an instance
    # of the same mesh and matrix, or another frame's, from the memo) is copied.
    claimed = memo.setdefault("claimed", set()) if memo is not None else set()
    for piece, each in zip(pieces, found, strict=True):
        if piece.parts == 1 and not piece.loose and isinstance(piece.owners[0], Instance):
            # a prototype's instances (a piece's owners are all instances or all objects)
            out += [
                instance_object(owner, one, claimed, defects)
                for owner, (one, defects) in zip(piece.owners, each, strict=True)
            ]
            continue
        for owner, (one, defects) in zip(piece.owners, each, strict=True):
            made = owned_object(owner, one, defects, piece, claimed)
            if isinstance(owner, Instance):
                out.append(made)
            elif piece.parts == 1:
                out[slots[id(owner)]] = made
            else:
                parted.setdefault(slots[id(owner)], []).append(made)
    flat = []
    for at, obj in enumerate(out):
        if at in parted:
            flat += parted[at]
        elif obj is not None:
            flat.append(obj)
    return flat


def recognised(pieces: list[Piece], share: Share | None, memo: dict | None) -> list[list]:
    """Each piece's recognitions with their defects (``with_defects``): from ``memo``
    where the piece's mesh and matrices are the ones recognised before, else anew (all
    of them without a memo)."""
    if memo is None:  # one frame: nothing to look up or keep (10^6 keys cost a second)
        fresh = recognise_alike([(p.verts, p.tris, p.matrices) for p in pieces], {}, share)
        return [with_defects(p, each, share) for p, each in zip(pieces, fresh, strict=True)]
    keys = []
    for piece in pieces:
        mesh = hashlib.blake2b(piece.verts.tobytes() + piece.tris.tobytes()).digest()
        flat = np.asarray(piece.matrices, np.float64).tobytes()  # 128 bytes a matrix
        keys.append([(mesh, flat[k : k + 128]) for k in range(0, len(flat), 128)])
    known = memo.setdefault("found", {})
    todo = [i for i, ks in enumerate(keys) if not all(k in known for k in ks)]
    fresh = recognise_alike(
        [(pieces[i].verts, pieces[i].tris, pieces[i].matrices) for i in todo], {}, share
    )
    for i, each in zip(todo, fresh, strict=True):
        for key, one in zip(keys[i], with_defects(pieces[i], each, share), strict=True):
            known[key] = one
    # the objects recognised anew, that an earlier frame had
    seen = memo.setdefault("names", set())
    names = [name_of(owner) for i in todo for owner in pieces[i].owners]
    memo["again"] = sorted(n for n in names if n in seen)
    seen.update(names)
    return [[known[key] for key in ks] for ks in keys]


def name_of(owner) -> str:
    return owner.name if isinstance(owner, Instance) else owner.name_full


def with_defects(piece: Piece, found: list, share: Share | None) -> list[tuple]:
    """The piece's recognitions, each with its mesh's defects: a hole (a primitive fits once
    its small boundary loops are closed) or faces turned inward (once per handedness of
    the matrices: a mirroring one turns every winding)."""
    missing = 0
    if all(f.shape is None for f in found):  # a flat sheet with faces turned over
        turned = reoriented(piece.verts, piece.tris)
        if turned is not None:
            again = recognise_alike([(*turned[:2], piece.matrices)], {}, share)[0]
            if all(f.shape is not None for f in again):
                found = again
    for keep_rim in (False, True):  # a closed solid's holes, then an open sheet's
        if any(f.shape is not None for f in found):
            break
        filled = fill(piece.verts, piece.tris, keep_rim)
        if filled is not None:
            v, t, closing = filled
            again = recognise_alike([(v, t, piece.matrices)], {}, share)[0]
            if all(f.shape is not None for f in again):
                found, missing = again, closing
    if not missing and any(f.shape is not None for f in found):
        missing = holes(
            next(f.shape for f in found if f.shape is not None), piece.verts, piece.tris
        )
    by_hand: dict[bool, tuple] = {}  # the defects in words, per handedness
    out = []
    hands = np.linalg.det(np.asarray(piece.matrices, dtype=np.float64)[:, :3, :3]) < 0
    for matrix, one, mirrored in zip(piece.matrices, found, hands.tolist(), strict=True):
        if one.shape is None:
            out.append((one, ()))
            continue
        if mirrored not in by_hand:
            world = piece.verts @ matrix[:3, :3].T + matrix[:3, 3]
            inward = inward_faces(one.shape, world, piece.tris, mirrored)
            by_hand[mirrored] = tuple(describe(inward, len(piece.tris), missing))
        out.append((one, by_hand[mirrored]))
    return out


def owned_object(
    owner, found: Recognition, defects: tuple, piece: Piece, claimed: set | None = None
) -> SceneObject:
    """The analysis's view of an object, an instance, or a part of either (``claimed``:
    see instance_object)."""
    if isinstance(owner, Instance):
        made = instance_object(owner, found, claimed)
    else:
        made = scene_object(owner, found)
    if piece.parts == 1 and not piece.loose:  # most objects and instances: nothing to add
        if not defects:
            return made
        return SceneObject.quick(
            made.name, made.shape, made.reason, made.deviation, made.detail, defects
        )
    detail = dict(made.detail or {})
    if piece.loose:
        detail["loose_vertices"] = piece.loose  # no face uses them: never rendered
    if piece.parts == 1:
        return replace(made, detail=detail or made.detail, defects=defects)
    name = f"{made.name} [part {piece.part}]"
    detail |= {"part_of": made.name, "part": piece.part, "parts": piece.parts}
    reason = made.reason
    if reason is not None:
        reason = f"part {piece.part} of {piece.parts} separate parts: {reason}"
    shape = made.shape.renamed(name) if made.shape is not None else None
    return replace(made, name=name, shape=shape, reason=reason, detail=detail, defects=defects)


def instance_object(
    inst: Instance, found: Recognition, claimed: set | None = None, defects: tuple = ()
) -> SceneObject:
    """The analysis's view of one instance, under its own name: its primitive renamed in
    place the first time it is met, if ``claimed`` (the ids of those renamed so) is given
    and the primitive is not in it; else a renamed copy."""
    shape = found.shape
    if shape is not None and shape.name != inst.name:
        if claimed is not None and id(shape) not in claimed:
            claimed.add(id(shape))
            shape.__dict__["name"] = inst.name  # placed for this instance alone
        else:
            shape = shape.renamed(inst.name)
    detail = {
        **(found.detail or {}),
        "prototype": inst.prototype,
        "instance_of": inst.source,
        "instancer": inst.instancer,
    }
    return SceneObject.quick(inst.name, shape, found.reason, found.deviation, detail, defects)
