"""The mesh-resolution trade per object: how far its mesh lies from the exact surface, and
what resolution (and how many triangles) a target gap and normal angle would take.

The formulas are the kinds' own (``recognise.resolution_for``, ``triangles_now``); this only
puts them in words and in the report. Nothing here imports bpy.
"""

from __future__ import annotations

from ..analytic.model import SceneObject
from ..analytic.recognise import resolution_for, triangles_now
from ..analytic.recognise.resolution import NoResolution, Resolution, meets


def object_size(obj: SceneObject) -> float:
    """The size a gap is a share of: the object's bounding-sphere radius."""
    return float(obj.shape.bounding_sphere()[1])


def trade(obj: SceneObject, gap: float | None = None, normal_deg: float | None = None) -> dict:
    """The report's ``trade`` of a recognised mesh object (see README: The report)."""
    return assess(obj, gap, normal_deg)[0]


def assess(obj: SceneObject, gap: float | None, normal_deg: float | None):
    """The trade, and the mesh the targets take (None: no target, or no resolution)."""
    d = obj.deviation
    out = {
        "gap": d.surface,
        "gap_share": d.surface / object_size(obj),
        "normal_deg": d.normal_deg,
        "triangles": None,
        "target": None,
        "needed": None,
        "reason": None,
    }
    detail = obj.detail or {}
    try:
        out["triangles"] = triangles_now(obj.shape, detail)
        if gap is None and normal_deg is None:
            out["reason"] = "no target given"
            return out, None
        out["target"] = {"gap": gap, "normal_deg": normal_deg}
        needed = resolution_for(obj.shape, gap, normal_deg, detail)
    except NoResolution as err:
        out["reason"] = str(err)
        return out, None
    out["needed"] = needed.as_dict()
    if not meets(needed, gap, normal_deg):
        out["reason"] = f"beyond the finest {needed.mesh.replace('_', ' ')} Blender builds"
    return out, needed


def describe(res: Resolution) -> str:
    """A mesh in Add > Mesh's words: "96 segments, 48 rings", "5 subdivisions"."""
    return ", ".join(f"{v:,} {k}" for k, v in res.params.items())


def panel_lines(obj: SceneObject, gap: float | None, normal_deg: float | None) -> list[str]:
    """The object properties' lines: the measured deviation and what the targets take."""
    t, res = assess(obj, gap, normal_deg)
    lines = [
        f"Mesh gap {t['gap']:.3g} ({100 * t['gap_share']:.3g}% of its size), "
        f"normals within {t['normal_deg']:.3g} deg"
    ]
    if t["triangles"] is not None:
        lines.append(f"Now {t['triangles']:,} triangles")
    if res is None:
        lines.append(t["reason"][0].upper() + t["reason"][1:])
        return lines
    want = " and ".join(
        x
        for x in (gap and f"gap <= {gap:.3g}", normal_deg and f"normals <= {normal_deg:.3g} deg")
        if x
    )
    lines.append(f"For {want}: {describe(res)}, {res.triangles:,} triangles")
    lines.append(f"  (gap {res.gap:.3g}, normals {res.normal_deg:.3g} deg)")
    if t["reason"]:
        lines.append(t["reason"][0].upper() + t["reason"][1:])
    return lines
