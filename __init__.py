# The hand-off Blender requires beside blender_manifest.toml; the add-on lives in addon/.
from .addon import register, unregister

__all__ = ["register", "unregister"]
