"""What a scene's objects are to the analysis: a primitive, or the reason there is none."""

from __future__ import annotations

from dataclasses import dataclass

from .analytic.shapes import Shape


@dataclass(frozen=True)
class Deviation:
    """How far a mesh may lie from its ideal surface, in world units / degrees."""

    surface: float  # deepest gap between a face and the ideal surface (the sagitta)
    outside: float  # farthest a vertex pokes outside the ideal surface (float noise)
    normal_deg: float  # largest angle between a face normal and the ideal normal on it

    def as_dict(self) -> dict:
        return {"surface": self.surface, "outside": self.outside, "normal_deg": self.normal_deg}


@dataclass(frozen=True)
class SceneObject:
    """One object of the scene as the analysis sees it."""

    name: str
    shape: Shape | None  # world space, named after the object; None if unsupported
    reason: str | None = None  # why it is not a primitive
    deviation: Deviation | None = None  # None for primitives given exactly (no mesh)
    detail: dict | None = None  # what the mesh was (segments, cap fill...)

    @property
    def kind(self) -> str:
        return self.shape.kind if self.shape is not None else "unsupported"


def supported(objects: list[SceneObject]) -> list[Shape]:
    """The primitives among the objects, in order."""
    return [o.shape for o in objects if o.shape is not None]
