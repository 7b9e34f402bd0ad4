"""Run Blender's own extension tool (bl_pkg's blender_ext.py) shipped inside the bpy wheel."""

import runpy
import sys
from importlib.util import find_spec
from pathlib import Path

root = Path(find_spec("bpy").submodule_search_locations[0])
tool = next(root.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"), None)
if tool is None:
    sys.exit(f"blender_ext.py not found under {root}")
sys.argv = [str(tool), *sys.argv[1:]]
runpy.run_path(str(tool), run_name="__main__")
