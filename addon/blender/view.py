"""Rays from the view you are looking through: the active 3D viewport's region."""

from __future__ import annotations

from ..analytic.inputs import InputError
from ..analytic.rays import Rays
from ..analytic.view_grid import view_rays
from .convert import matrix_array


def viewport(context):
    """(region, region_3d) of the 3D viewport the context is in, or else the first one on
    the screen; None when there is none (headless)."""
    area = context.area if getattr(context.area, "type", None) == "VIEW_3D" else None
    screen = context.screen or getattr(context.window, "screen", None)
    if area is None and screen is not None:
        area = next((a for a in screen.areas if a.type == "VIEW_3D"), None)
    if area is None:
        return None
    region = next((r for r in area.regions if r.type == "WINDOW"), None)
    space = area.spaces.active
    if region is None or getattr(space, "region_3d", None) is None:
        return None
    return region, space.region_3d


def active_view_rays(context, stride: int) -> Rays:
    """The viewport's rays at ``stride``; InputError when there is no viewport."""
    found = viewport(context)
    if found is None:
        raise InputError("no 3D viewport to look through: cast from the camera, a file or Empties")
    region, r3d = found
    try:
        return view_rays(
            matrix_array(r3d.view_matrix),
            matrix_array(r3d.window_matrix),
            (region.width, region.height),
            stride,
        )
    except ValueError as err:
        raise InputError(f"the 3D viewport: {err}") from None
