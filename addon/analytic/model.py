"""What a scene's objects are to the analysis: a primitive, or the reason there is none."""

from __future__ import annotations

from dataclasses import dataclass

from .kinds import Kind
from .recognise.mesh import Deviation


@dataclass(frozen=True)
class SceneObject:
    """One object of the scene as the analysis sees it."""

    name: str
    shape: Kind | None  # world space, named after the object; None if unsupported
    reason: str | None = None  # why it is not a primitive
    deviation: Deviation | None = None  # None for primitives given exactly (no mesh)
    detail: dict | None = None  # what the mesh was (segments, cap fill...)
    # Defects of its mesh found without a ray (a hole, faces turned inward): each fails
    # the file in its own right.
    defects: tuple[str, ...] = ()

    @classmethod
    def quick(cls, name, shape, reason, deviation, detail, defects=()) -> SceneObject:
        """The same as ``SceneObject(...)`` at a third of its cost (a frozen dataclass's
        __init__ sets each field through object.__setattr__): one an instance, 10^6."""
        made = object.__new__(cls)
        d = made.__dict__
        d["name"], d["shape"], d["reason"] = name, shape, reason
        d["deviation"], d["detail"], d["defects"] = deviation, detail, defects
        return made

    @property
    def kind(self) -> str:
        return self.shape.kind if self.shape is not None else "unsupported"


def supported(objects: list[SceneObject]) -> list[Kind]:
    """The primitives among the objects, in order."""
    return [o.shape for o in objects if o.shape is not None]
