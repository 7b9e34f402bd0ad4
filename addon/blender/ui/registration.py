"""What Blender registers when the extension is enabled, and removes when it is disabled.

Order: properties, operators, panels, then the draw handler, the load_pre handler and
the ``blender -c analytic_raycast`` command; unregister undoes each in reverse, the
draw handler and the command by the handles they returned.
"""

from __future__ import annotations

import bpy
from bpy.app.handlers import persistent

from . import operators, panel, props, state
from .draw import viewport_callback

_handles: dict = {}


@persistent
def _on_load_pre(*_args) -> None:
    """A new file: the cached analyses belong to the old one."""
    state.clear()


def _cli(argv: list[str]) -> int:
    from ...cli import main

    return main(argv, inside_blender=True)


def register() -> None:
    props.register()
    for cls in operators.CLASSES + panel.CLASSES:
        bpy.utils.register_class(cls)
    # Adding the handler touches no GPU state; it is only called when a viewport draws.
    _handles["draw"] = bpy.types.SpaceView3D.draw_handler_add(
        viewport_callback, (), "WINDOW", "POST_VIEW"
    )
    bpy.app.handlers.load_pre.append(_on_load_pre)
    if hasattr(bpy.utils, "register_cli_command"):
        _handles["cli"] = bpy.utils.register_cli_command("analytic_raycast", _cli)


def unregister() -> None:
    cli = _handles.pop("cli", None)
    if cli is not None:
        bpy.utils.unregister_cli_command(cli)
    if _on_load_pre in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.remove(_on_load_pre)
    draw = _handles.pop("draw", None)
    if draw is not None:
        bpy.types.SpaceView3D.draw_handler_remove(draw, "WINDOW")
    for cls in reversed(operators.CLASSES + panel.CLASSES):
        if cls.is_registered:
            bpy.utils.unregister_class(cls)
    props.unregister()
    state.clear()


def registered() -> dict:
    """What is registered now (for tests and diagnostics)."""
    return {
        "draw_handler": "draw" in _handles,
        "cli": "cli" in _handles,
        "load_pre": _on_load_pre in bpy.app.handlers.load_pre,
        "operator": hasattr(bpy.types, "ANALYTIC_RAYCAST_OT_cast"),
        "scene_settings": hasattr(bpy.types.Scene, "analytic_raycast"),
    }
