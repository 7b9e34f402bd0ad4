# The hand-off Blender requires beside blender_manifest.toml; the add-on lives in addon/.
# The import waits for the call, so tools that import this file on its own (pytest does,
# as the package of the repository's root) do not pull the add-on in.


def register() -> None:
    from .addon import register

    register()


def unregister() -> None:
    from .addon import unregister

    unregister()
