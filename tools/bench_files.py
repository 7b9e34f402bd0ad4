"""The benchmark's scenes as .blend files, with a camera framing them as ``bench_scenes.camera``
does: what a user validates, so that whole commands can be timed on them.

    python tools/bench_files.py OUT.blend COUNT [--kinds all|seed] [--offset X Y Z]
        [--ortho] [--linked]

Objects are meshes of 32 segments made by ``blender.build.add_object``; ``--linked`` makes
every object of a kind share the first one's mesh (linked duplicates, Alt+D), each turned
and scaled on its own; ``--offset`` moves the whole scene (and its camera).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench_scenes import ALL_KINDS, DEPTH, SEED_KINDS, WINDOW, primitives  # noqa: E402


def build(
    count: int,
    kinds=ALL_KINDS,
    offset=(0.0, 0.0, 0.0),
    ortho=False,
    linked=False,
    segments: int = 32,
    seed: int = 1,
) -> None:
    """The current file emptied and filled with ``count`` primitives and a Full-HD camera."""
    import bpy

    from addon.blender.build import add_object
    from addon.blender.files import quiet

    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    offset = np.asarray(offset, float)
    rng = np.random.default_rng(seed)
    first: dict = {}
    for shape in primitives(count, 1.5, seed=seed, kinds=kinds):
        kind = type(shape).__name__
        if linked and kind in first:  # Alt+D: the kind's first mesh, a transform of its own
            obj = bpy.data.objects.new(shape.name, first[kind].data)
            scene.collection.objects.link(obj)
            obj.matrix_world = first[kind].matrix_world
            obj.rotation_euler = rng.uniform(-np.pi, np.pi, 3).tolist()
            obj.scale = (np.array(obj.scale) * rng.uniform(0.7, 1.3)).tolist()
            obj.location = shape.bounding_sphere()[0].tolist()
        else:
            obj = add_object(shape, segments=segments)
            first.setdefault(kind, obj)
        obj.location = (np.array(obj.location) + offset).tolist()
    data = bpy.data.cameras.new("Camera")
    cam = bpy.data.objects.new("Camera", data)
    scene.collection.objects.link(cam)
    cam.location = (offset + (0, 0, DEPTH)).tolist()  # looking down -z, as the bench's grid
    data.sensor_fit = "HORIZONTAL"
    if ortho:
        data.type, data.ortho_scale = "ORTHO", WINDOW[0]
    else:
        data.sensor_width = 36.0
        data.lens = data.sensor_width * DEPTH / WINDOW[0]
    data.clip_end = 1000.0
    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y = 1920, 1080
    scene.render.resolution_percentage = 100
    bpy.context.view_layer.update()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out")
    p.add_argument("count", type=int)
    p.add_argument("--kinds", choices=("all", "seed"), default="all")
    p.add_argument("--offset", nargs=3, type=float, default=(0.0, 0.0, 0.0))
    p.add_argument("--ortho", action="store_true")
    p.add_argument("--linked", action="store_true")
    args = p.parse_args()
    build(
        args.count,
        ALL_KINDS if args.kinds == "all" else SEED_KINDS,
        args.offset,
        args.ortho,
        args.linked,
    )
    import bpy

    bpy.ops.wm.save_as_mainfile(filepath=str(Path(args.out).resolve()), compress=False)


if __name__ == "__main__":
    main()
