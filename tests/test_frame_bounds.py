"""Frames too large for the machine: refused before they start with the stride that fits
(thin frames too, maps counted), out-of-range strides and sizes in one line, and a
snapshot bounded whatever the frame."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers.cli import run_cli
from helpers.scenes import make_scene

from addon.analytic.inputs import available_memory
from addon.analytic.rays import stride_that_fits, window_pixels
from addon.outputs.request import bytes_per_ray


def rays_at(rows, cols, k):
    return len(window_pixels(*rows, k)) * len(window_pixels(*cols, k))


def most_at(rows, cols, k):  # what a window cast at k may hold, wherever it starts
    return -(-(rows[1] - rows[0]) // k) * -(-(cols[1] - cols[0]) // k)


@pytest.mark.parametrize(
    "rows, cols",
    [
        ((0, 1), (0, 4294967297)),
        ((0, 65536), (0, 65536)),
        ((3, 1080), (17, 1920)),
        ((0, 4), (0, 65536)),
    ],
)
def test_the_stride_that_fits_is_the_smallest_that_does(rows, cols):
    for cost, budget in ((480.0, 2**33), (160.0, 1e6), (1e3, 1e3 + 1)):
        k = stride_that_fits(rows, cols, 1, cost, budget)
        assert k is not None
        assert rays_at(rows, cols, k) * cost <= most_at(rows, cols, k) * cost <= budget
        assert k == 1 or most_at(rows, cols, k - 1) * cost > budget
    assert stride_that_fits(rows, cols, 1, 1e3, 999) is None  # not one ray fits


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    return make_scene(tmp_path_factory.mktemp("bounds") / "scene.blend", "PERSP", 3)


def test_a_frame_too_large_is_refused_with_the_stride_that_fits_what_was_asked(scene, tmp_path):
    size = (65536, 65536)
    for extra, images in (
        ([], False),
        (["--images", tmp_path / "maps"], True),
        (["--compare", "none"], False),
    ):
        # The command measures the memory available when it runs: between the two
        # readings here (other processes come and go on a shared machine).
        before = 0.8 * available_memory()
        done = run_cli(
            "validate", scene, "--report", tmp_path / "r.json", "--resolution", *size, *extra
        )
        after = 0.8 * available_memory()
        assert done.returncode == 2
        line = done.stderr.strip()
        assert len(line.splitlines()) == 1 and "4,294,967,296 rays" in line
        k = int(line.rsplit("use a stride of ", 1)[1].split()[0])
        cost = bytes_per_ray("none" if "none" in extra else "bvh", images)
        whole = ((0, size[1]), (0, size[0]))
        assert rays_at(*whole, k) * cost <= max(before, after)
        assert min(before, after) < rays_at(*whole, k - 1) * cost
        assert not (tmp_path / "r.json").exists() and not (tmp_path / "maps").exists()


def test_strides_and_sizes_out_of_range_are_one_line(scene, tmp_path):
    for args, words in (
        (["--stride", 10**20], "--stride: must be at most 65,536"),
        (["--resolution", 1, 1], "Blender renders 4 to 65,536 pixels a side"),
        (["--resolution", 70000, 4], "not 70,000"),
    ):
        done = run_cli("validate", scene, "--report", tmp_path / "r.json", *args)
        assert done.returncode == 2 and words in done.stderr
        assert len(done.stderr.strip().splitlines()) == 1, done.stderr


def test_the_snapshot_is_bounded_whatever_the_frame(scene, tmp_path):
    from addon.blender.snapshot import read_png
    from addon.blender.validate import SNAPSHOT_SIDE

    done = run_cli(
        "validate",
        scene,
        "--report",
        tmp_path / "r.json",
        "--resolution",
        16384,
        8,
        "--stride",
        64,
        "--images",
        tmp_path / "maps",
    )
    assert done.returncode == 0, done.stderr
    report = json.loads((tmp_path / "r.json").read_text())
    info = report["images"]["snapshot_info"]
    assert info["size"] == [SNAPSHOT_SIDE, 4] and info["overlays"] == "gpu"  # 4: Blender's least
    picture = read_png(tmp_path / "r.json/../maps/scene/snapshot.png")
    assert picture.shape == (4, SNAPSHOT_SIDE, 4)
    assert np.isfinite(picture).all()
