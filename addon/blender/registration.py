"""What Blender registers when the extension is enabled, and removes when disabled."""

from __future__ import annotations


def register() -> None:
    pass


def unregister() -> None:
    pass
