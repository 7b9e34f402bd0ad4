"""A mesh's separate parts, and what never renders: the pieces a recogniser takes one by one.

Objects joined with Ctrl+J, an Array that does not merge, a Mirror without Clipping: one
mesh of several parts that share no vertex (after coincident vertices are welded, as
Edge Split leaves them), each of which may be a primitive. Vertices no triangle uses
(loose vertices, the ends of loose edges) belong to no face and never render: they are
left out, and counted.
"""

from __future__ import annotations

import numpy as np

from .mesh import weld


def labels(tris: np.ndarray, vertex_count: int) -> np.ndarray:
    """(V,) each vertex's part: the smallest vertex index it is connected to through the
    triangles (T, 3). Min-label propagation over the edges with pointer jumping: a few
    passes of whole-array operations, whatever the mesh's size."""
    label = np.arange(vertex_count)
    if not len(tris):
        return label
    a = tris.reshape(-1)
    b = np.roll(tris, -1, axis=1).reshape(-1)
    while True:
        low = np.minimum(label[a], label[b])
        new = label.copy()
        np.minimum.at(new, a, low)
        np.minimum.at(new, b, low)
        new = new[new]  # jump: a label's own label
        if np.array_equal(new, label):
            return label
        label = new


def split(verts: np.ndarray, tris: np.ndarray) -> tuple[list[tuple[np.ndarray, np.ndarray]], int]:
    """The mesh's parts as (vertices (V_k, 3), triangles (T_k, 3)) each, in the order of
    their first vertex, every part's vertices only those its triangles use; and how many
    vertices no triangle uses (left out). One part: the mesh as it is, less the loose
    vertices."""
    used = np.zeros(len(verts), bool)
    used[tris.reshape(-1)] = True
    loose = int(len(verts) - used.sum())
    if not len(tris):
        return [], loose
    welded_v, welded_t = weld(verts, tris)
    part = labels(welded_t, len(welded_v))[welded_t[:, 0]]  # (T,) each triangle's part
    firsts, which = np.unique(part, return_inverse=True)
    out = []
    for k in range(len(firsts)):
        mine = tris[which == k]
        keep = np.unique(mine.reshape(-1))
        remap = np.full(len(verts), -1)
        remap[keep] = np.arange(len(keep))
        out.append((verts[keep], remap[mine]))
    return out, loose
