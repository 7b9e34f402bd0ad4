"""Analytic Raycast: exact ray casting against a scene's spheres, ellipsoids, cylinders,
cones, boxes, planes and discs.

``addon.analytic`` is numpy only; ``addon.blender`` needs bpy and is imported only
when Blender registers the add-on or a command needs it.
"""

from __future__ import annotations

import tomllib
from pathlib import Path


def _version() -> str:
    manifest = Path(__file__).resolve().parent.parent / "blender_manifest.toml"
    try:
        return tomllib.loads(manifest.read_text())["version"]
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        return "unknown"


__version__ = _version()


def register() -> None:
    from .blender.ui import registration

    registration.register()


def unregister() -> None:
    from .blender.ui import registration

    registration.unregister()
