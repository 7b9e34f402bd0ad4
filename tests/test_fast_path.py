"""The image-space fast path against the simple path of the foundation (numpy only)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers.cameras import camera
from helpers.shapes import ALL_KINDS, random_rotation, random_shapes

from addon.analytic import image_pass, pixels
from addon.analytic.blocks import bounding_balls, frame_pairs
from addon.analytic.cull import code_matrix, inside_run, outside
from addon.analytic.image_pass import TWO_THREADS, trace_frame
from addon.analytic.kinds import Box, Cylinder, Sphere, table_name
from addon.analytic.packed import Packed
from addon.analytic.rays import Grid, grid_rays
from addon.analytic.tracer import FEW_RAYS, KEEP_CODES, MAX_CANDIDATES, keeps_codes, trace


def explicit(rays):
    """The same rays without their grid: the simple path tests every pair."""
    return rays.subset(np.arange(len(rays)))


def assert_same_nearest(fast, simple, exact=()) -> int:
    """The same hits on the same objects, within 1e-12 relative (the frame kernels use the
    frame's column and row parts, the simple path every ray on its own); bit for bit on
    the objects ``exact``, which take the generic kernel on the frame too. How many hits
    were compared bit for bit."""
    hit = fast.nearest >= 0
    assert np.array_equal(hit, simple.nearest >= 0)
    f, s = fast.nearest[hit], simple.nearest[hit]
    assert np.array_equal(fast.hit_obj[f], simple.hit_obj[s])
    same = np.isin(fast.hit_obj[f], list(exact))
    fs, ss = f[same], s[same]
    assert np.array_equal(fast.hit_t[fs], simple.hit_t[ss])
    assert np.array_equal(fast.hit_normal[fs], simple.hit_normal[ss])
    assert np.array_equal(fast.hit_point[fs], simple.hit_point[ss])
    scale = np.abs(fast.hit_point[f]).max(initial=1.0)
    np.testing.assert_allclose(fast.hit_t[f], simple.hit_t[s], rtol=1e-12, atol=0)
    np.testing.assert_allclose(fast.hit_point[f], simple.hit_point[s], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(fast.hit_normal[f], simple.hit_normal[s], rtol=0, atol=1e-12)
    return int(same.sum())


@pytest.mark.parametrize("ortho", [True, False])
@pytest.mark.parametrize("bounds", ["exercise", "tight"])
@pytest.mark.parametrize("stride", [1, 3])
@pytest.mark.parametrize("kinds", ["seed's", "all"])
def test_fast_path_equals_the_simple_path(rng, ortho, bounds, stride, kinds):
    # VertexSpread beyond the frame: many are partly outside. Every kind under random maps too.
    shapes = random_shapes(rng, 24) if kinds == "seed's" else random_shapes(rng, 32, ALL_KINDS)
    rays = grid_rays(camera(rng, ortho, stride=stride))
    fast = trace(rays, shapes, bounds, complete=False)
    simple = trace(explicit(rays), shapes, bounds, complete=True)
    assert not fast.complete and simple.complete
    assert (fast.nearest >= 0).sum() > 500
    assert_same_nearest(fast, simple)
    if kinds == "all":  # every kind's frame kernels were there to agree
        hit = {table_name(type(shapes[j])) for j in np.unique(fast.hit_obj)}
        assert hit == set(ALL_KINDS), hit
    # The blocks skip only pairs the seed's tests cull: the same count of candidates.
    assert np.array_equal(fast.candidates_per_ray, simple.candidates_per_ray)
    # Each object's hits, nearest or not, counted as the depth pass goes: every hit's.
    assert np.array_equal(fast.object_hits, simple.object_hits)
    assert fast.object_hits.sum() > (fast.nearest >= 0).sum()  # objects behind others
    assert fast.pairs_culled == int(np.sum(code_matrix(explicit(rays), shapes, bounds) != 0))


@pytest.mark.parametrize("ortho", [True, False])
def test_objects_on_the_frame_edges_and_beyond(rng, ortho):
    grid = camera(rng, ortho, width=120, height=80)
    m = grid.matrix
    right, up, back, eye = m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3]
    # Centres on the border of the view (at 20 units) and just outside it.
    depth = 20.0
    reach_x = 9.0 if ortho else 0.45 * depth
    reach_y = reach_x * 80 / 120
    shapes = []
    for i, (sx, sy) in enumerate([(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1.08, 0), (0, -1.1)]):
        c = eye - depth * back + sx * reach_x * right + sy * reach_y * up
        kind = i % 3
        if kind == 0:
            shapes.append(Sphere(f"s{i}", c, 1.3))
        elif kind == 1:
            shapes.append(Cylinder(f"c{i}", c - right, c + up, 0.7, capped=bool(i % 2)))
        else:
            shapes.append(Box(f"b{i}", c, random_rotation(rng) * 1.5))
    rays = grid_rays(grid)
    fast = trace(rays, shapes, "tight", complete=False)
    simple = trace(explicit(rays), shapes, "tight", complete=True)
    assert len(set(fast.hit_obj.tolist())) >= 5
    assert_same_nearest(fast, simple)


def test_a_camera_inside_a_sphere_and_objects_behind_it(rng):
    grid = camera(rng, ortho=False)
    eye, back = grid.matrix[:3, 3], grid.matrix[:3, 2]
    shapes = [
        Sphere("around", eye, 3.0),
        Sphere("behind", eye + 10 * back, 2.0),
        Box("straddling", eye - 0.5 * back, np.eye(3) * 2),
    ]
    rays = grid_rays(grid)
    fast = trace(rays, shapes, complete=False)
    simple = trace(explicit(rays), shapes, complete=True)
    # The camera inside "around": the generic kernel's far root on the frame, same bits.
    assert assert_same_nearest(fast, simple, exact={0}) > 1000
    assert not np.any(fast.hit_obj == 1)  # nothing behind the camera is hit


@pytest.mark.parametrize("bounds", ["exercise", "tight"])
def test_objects_across_and_behind_an_orthographic_cameras_plane(rng, bounds):
    """Rays start on the camera's plane: objects it cuts take the generic kernels with the
    seed's per-pixel tests (some origins are in front of their far side: BEHIND)."""
    grid = camera(rng, ortho=True)
    right, up, back, eye = (grid.matrix[:3, i] for i in range(4))
    shapes = [
        Sphere("cut", eye + 2 * right, 2.5),
        Cylinder("cut tube", eye - 3 * right - back, eye - 3 * right + back + up, 1.5, False),
        Box("cut box", eye + up * 2 - back, random_rotation(rng) * 2.5),
        Sphere("behind", eye + 8 * back, 3.0),
        Cylinder("along the rays", eye - 20 * back + 4 * up, eye - 12 * back + 4 * up, 1.0),
        Sphere("ahead", eye - 15 * back - 4 * right, 3.0),
    ]
    rays = grid_rays(grid)
    fast = trace(rays, shapes, bounds, complete=False)
    simple = trace(explicit(rays), shapes, bounds, complete=True)
    assert_same_nearest(fast, simple)
    assert np.array_equal(fast.candidates_per_ray, simple.candidates_per_ray)
    assert set(fast.hit_obj.tolist()) == {0, 1, 2, 4, 5}  # all but the one behind the plane


def test_hits_of_a_frame_trace_are_found_by_ray(rng):
    """A frame trace groups its hits by kind, not by ray; hits_of() and nearest still
    find each ray's hit."""
    shapes = random_shapes(rng, 12)
    rays = grid_rays(camera(rng, ortho=False, width=64, height=36))
    fast = trace(rays, shapes, complete=False)
    hit = np.flatnonzero(fast.nearest >= 0)
    assert len(hit) > 100
    assert np.array_equal(fast.hit_ray[fast.nearest[hit]], hit)
    for ray in hit[:: max(1, len(hit) // 50)]:
        s = fast.hits_of(int(ray))
        assert s.stop - s.start == 1 and fast.hit_ray[s.start] == ray
    assert fast.hits_of(int(np.flatnonzero(fast.nearest < 0)[0])) == slice(0, 0)


@pytest.mark.parametrize("ortho", [True, False])
def test_single_precision_on_a_frame(rng, ortho):
    """On request the frame is intersected in float32 (the generic kernels): nearly the
    same hits, distances to float32 accuracy, and the trace says so."""
    shapes = random_shapes(rng, 16)
    rays = grid_rays(camera(rng, ortho))
    double = trace(rays, shapes, complete=False)
    single = trace(rays, shapes, complete=False, precision="single")
    assert single.precision == "single" and double.precision == "double"
    both = (double.nearest >= 0) & (single.nearest >= 0)
    assert np.mean((double.nearest >= 0) != (single.nearest >= 0)) < 1e-3
    a, b = double.nearest[both], single.nearest[both]
    same = double.hit_obj[a] == single.hit_obj[b]
    assert same.mean() > 0.999
    np.testing.assert_allclose(single.hit_t[b[same]], double.hit_t[a[same]], rtol=1e-4)
    assert not np.array_equal(single.hit_t[b[same]], double.hit_t[a[same]])


@pytest.mark.parametrize("ortho", [True, False])
def test_far_from_the_origin(rng, ortho):
    """Camera and scene 1e7 from the origin: the frame kernels cancel the large
    coordinates first and see exactly the stored origins, so they stay within 1e-12 of
    the simple path (a half-ulp shift of an origin there would move grazing hits 1e-8)."""
    shift = np.array([1e7, -0.6e7, 0.3e7])
    grid = camera(rng, ortho)
    m = grid.matrix.copy()
    m[:3, 3] += shift
    grid = Grid(
        grid.rows, grid.cols, grid.stride, grid.width, grid.height, grid.corners, m, grid.ortho
    )
    shapes = []
    for s in random_shapes(rng, 16):
        if isinstance(s, Sphere):
            shapes.append(Sphere(s.name, s.center + shift, s.radius))
        elif isinstance(s, Cylinder):
            shapes.append(Cylinder(s.name, s.c1 + shift, s.c2 + shift, s.radius, s.capped))
        else:
            shapes.append(Box(s.name, s.apex + shift, s.edges))
    rays = grid_rays(grid)
    fast = trace(rays, shapes, complete=False)
    simple = trace(explicit(rays), shapes, complete=True)
    assert (fast.nearest >= 0).sum() > 500
    assert_same_nearest(fast, simple)


@pytest.mark.parametrize("ortho", [True, False])
def test_the_same_frame_trace_on_one_thread_and_two(rng, ortho):
    """The hits two threads collect, object by object into slices fixed beforehand, are the
    ones one thread finds, in the same order, bit for bit."""
    shapes = random_shapes(rng, 30, ALL_KINDS)
    rays = grid_rays(camera(rng, ortho, width=1024, height=512))
    assert len(rays) >= TWO_THREADS  # large enough for the second thread
    packed = Packed(shapes)
    results = [trace_frame(rays, shapes, "tight", packed, packed, rays, threads=n) for n in (1, 2)]
    (f1, h1, _), (f2, h2, _) = results
    assert len(h1.ray) > 100000
    for name in ("ray", "obj", "t", "point", "normal", "nearest"):
        assert np.array_equal(getattr(h1, name), getattr(h2, name)), name
    assert np.array_equal(f1.candidates, f2.candidates)
    assert np.array_equal(f1.candidate_objects, f2.candidate_objects)


@pytest.mark.parametrize("ortho", [True, False])
def test_a_sheared_camera_takes_the_per_pixel_forms(rng, ortho):
    """A camera under a sheared parent has no separable frame: its rays are normalised one
    by one, culled by the seed's per-pixel tests and intersected by the generic kernels,
    and still agree with the simple path (bit for bit: the same formulas)."""
    grid = camera(rng, ortho)
    grid.matrix[:3, 1] += 0.3 * grid.matrix[:3, 0]
    assert not grid.separable
    rays = grid_rays(grid)
    lengths = np.linalg.norm(rays.directions, axis=1)
    np.testing.assert_allclose(lengths, 1.0, rtol=0, atol=4e-16)
    shapes = random_shapes(rng, 16)
    fast = trace(rays, shapes, complete=False)
    simple = trace(explicit(rays), shapes, complete=True)
    assert (fast.nearest >= 0).sum() > 500
    assert assert_same_nearest(fast, simple, exact=range(len(shapes))) == (fast.nearest >= 0).sum()


def test_runs_of_columns_and_rows_are_the_seeds_rectangle_test(rng):
    """The rectangle test along one frame axis, by bisection, passes exactly the entries
    outside() passes: bounds on an entry (culled), between entries, beyond either end,
    increasing and decreasing axes."""
    for _ in range(200):
        x = np.cumsum(rng.uniform(0.1, 1.0, rng.integers(1, 40)))
        if rng.random() < 0.5:
            x = x[::-1].copy()
        lo, hi = np.sort(rng.choice(np.r_[x, rng.uniform(x.min() - 2, x.max() + 2, 4)], 2))
        passes = np.flatnonzero(~outside(x, lo, hi))
        first, stop = inside_run(x, lo, hi)
        assert np.array_equal(np.arange(first, stop), passes), (x, lo, hi)


@pytest.mark.parametrize("threads", [1, 2])
def test_a_tie_goes_to_the_lower_index(threads):
    """Two boxes with the same front face give bit-equal distances there: the object
    listed first keeps the pixel, as in the simple path."""
    rows, cols = 512, 1024
    half_w, half_h = 10.0, 5.0
    corners = np.array(
        [
            [half_w, half_h, -1],
            [half_w, -half_h, -1],
            [-half_w, -half_h, -1],
            [-half_w, half_h, -1],
        ],
        float,
    )
    m = np.eye(4)
    m[:3, 3] = (0, 0, 20)
    grid = Grid(rows, cols, 1, cols, rows, corners, m, True)
    rays = grid_rays(grid)
    assert len(rays) >= TWO_THREADS
    small = Box("small", (-2.0, -1.0, 0.0), np.diag([4.0, 2.0, 1.0]))  # index 0, lower rows
    tall = Box("tall", (-4.0, -4.0, 0.0), np.diag([8.0, 8.0, 1.0]))  # index 1, starts higher
    packed = Packed([small, tall])
    f, h, _ = trace_frame(rays, [small, tall], "tight", packed, packed, rays, threads=threads)
    on_small = (np.abs(rays.o[0]) < 1.9) & (np.abs(rays.o[1]) < 0.9)
    assert on_small.sum() > 10000
    hit = h.nearest[on_small]
    assert np.all(hit >= 0)
    assert np.array_equal(h.t[hit], np.full(len(hit), 19.0))  # the tie, bit for bit
    assert np.all(h.obj[hit] == 0)  # the lower index wins it
    simple = trace(explicit(rays), [small, tall], complete=True)
    assert np.array_equal(simple.hit_obj[simple.nearest[on_small]], np.zeros(on_small.sum()))


def test_the_code_matrix_is_each_objects_own_cull(rng):
    """code_matrix tests every object at once on rays that are not parallel: the codes of
    cull_codes object by object, bit for bit, and the candidates read off it are theirs."""
    from addon.analytic.cull import candidate_rays, candidates_of, cull_codes
    from addon.analytic.rays import make_rays

    shapes = random_shapes(rng, 300, ALL_KINDS)
    origins = rng.normal(size=(700, 3)) * 4
    for o in (origins, origins[0]):  # rays of their own origins, and of one shared origin
        rays = make_rays(o, rng.normal(size=(700, 3)))
        assert not rays.parallel
        codes = code_matrix(rays, shapes, "tight")
        own = np.stack([cull_codes(rays, s, "tight") for s in shapes], axis=1)
        assert np.array_equal(codes, own)
        assert 0 < (codes == 0).sum() < codes.size // 2  # both outcomes occur
        read = {(j, int(i)) for j, idx in candidates_of(codes) for i in idx}
        assert read == {(j, int(i)) for j, idx in candidate_rays(rays, shapes) for i in idx}


@pytest.mark.parametrize("near", [0.0, 3.0])
@pytest.mark.parametrize("sheared", [False, True])
@pytest.mark.parametrize("stride", [1, 7])
def test_a_frames_listed_codes_are_the_code_matrix(rng, near, sheared, stride):
    """The codes of a report's listed rays of a perspective frame, worked only on the
    blocks' pairs and the pairs of objects wholly behind the camera, are code_matrix's on
    those rays, bit for bit: candidates, spheres missed and spheres behind, with objects
    across the near plane, behind the camera, off the frame and around it, on a stride
    grid, and on a sheared camera (no blocks: every pair)."""
    from addon.analytic.cull import (
        BEHIND,
        BOUNDING_SPHERE,
        REASONS,
        candidates_of,
        dense_row,
        frame_codes,
        ray_codes,
    )

    grid = dataclasses.replace(camera(rng, False, width=320, height=180, stride=stride), near=near)
    if sheared:
        grid.matrix[:3, 1] += 0.3 * grid.matrix[:3, 0]
    rays = grid_rays(grid)
    eye, back = grid.matrix[:3, 3], grid.matrix[:3, 2]
    shapes = random_shapes(rng, 300, ALL_KINDS)
    shapes += [
        Sphere(f"behind {k}", eye + back * (2 + k) + rng.normal(size=3), 1.5) for k in range(20)
    ]
    shapes += [Sphere("across the near plane", eye - back * 3.0, 1.0), Sphere("around", eye, 2.0)]
    shapes += [Sphere(f"off {k}", rng.normal(size=3) * 60, 0.5) for k in range(30)]
    listed = np.unique(rng.integers(0, rays.n, 400))
    pairs, found = frame_codes(rays, listed, shapes)
    plain = code_matrix(rays.subset(listed), shapes, "tight")
    codes = pairs.dense()
    assert codes.tobytes() == plain.tobytes()
    if not sheared:  # the pairs tested, not the whole table
        assert len(pairs.code) < codes.size // 4
    read = candidates_of(plain)
    assert [j for j, _ in found] == [j for j, _ in read]
    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(found, read, strict=True))
    for code in (0, BOUNDING_SPHERE, BEHIND):
        assert (codes == code).sum() > 100, code
    # A report's ray entry reads a row of either form alike.
    for q in range(0, len(listed), 7):
        counts, candidates = ray_codes(pairs, q)
        assert counts.tolist() == ray_codes(plain, q)[0].tolist()
        assert counts.tolist() == np.bincount(plain[q], minlength=len(REASONS)).tolist()
        assert candidates.tolist() == np.flatnonzero(plain[q] == 0).tolist()
        assert dense_row(pairs, q).tobytes() == plain[q].tobytes()


def test_few_rays_on_many_objects_keep_every_hit_and_the_frames_nearest(rng):
    """A stride-64 frame of a scene of thousands of objects (more pairs than KEEP_CODES):
    the trace keeps every hit and the cull codes (keeps_codes), and its nearest hits and
    candidates are the frame pass's. Parallel rays keep the frame pass."""
    shapes = random_shapes(rng, 2400, ALL_KINDS)
    rays = grid_rays(camera(rng, False, width=1280, height=720, stride=24))  # 30 x 54
    assert len(rays) * len(shapes) > KEEP_CODES and len(rays) <= FEW_RAYS
    assert keeps_codes(rays, len(shapes))
    assert not keeps_codes(grid_rays(camera(rng, True, 1280, 720, 24)), len(shapes))
    chosen = trace(rays, shapes)
    assert chosen.complete and chosen.cull_codes is not None
    frame = trace(rays, shapes, complete=False)
    assert (frame.nearest >= 0).sum() > 200
    assert_same_nearest(frame, chosen)
    assert np.array_equal(frame.candidates_per_ray, chosen.candidates_per_ray)
    assert np.array_equal(frame.object_hits, chosen.object_hits)
    assert chosen.pairs_culled == int(np.sum(chosen.cull_codes != 0)) == frame.pairs_culled
    # Objects that each cover the whole frame (nested spheres about the point looked at):
    # every pair a hit to hold, so the frame pass keeps the nearest only.
    nested = [Sphere(f"s{i}", np.zeros(3), r) for i, r in enumerate(np.linspace(10, 19, 1500))]
    assert len(rays) * len(nested) > MAX_CANDIDATES and keeps_codes(rays, len(nested))
    big = trace(rays, nested)
    assert not big.complete and big.cull_codes is None
    assert (big.hit_obj == len(nested) - 1).all() and len(big.hit_t) == len(rays)
    assert big.object_hits.sum() == len(rays) * len(nested)


@pytest.mark.parametrize("ortho", [True, False])
def test_each_objects_hits_are_counted_alike_on_every_route(rng, ortho):
    """``object_hits`` (a report's rays_hit, its summary's hit_pairs): how many rays hit
    each object, nearest or not, and only before the rays' end (here a far clip plane
    through the middle of the scene): the frame pass, the pass over loose rays and the
    complete trace count the same."""
    shapes = random_shapes(rng, 40, ALL_KINDS)
    grid = camera(rng, ortho)
    grid = Grid(
        grid.rows,
        grid.cols,
        grid.stride,
        grid.width,
        grid.height,
        grid.corners,
        grid.matrix,
        grid.ortho,
        near=0.5,
        far=20.0,
    )
    rays = grid_rays(grid)
    assert rays.t_max is not None
    frame = trace(rays, shapes, complete=False)
    loose = trace(explicit(rays), shapes, complete=False)
    every = trace(explicit(rays), shapes, complete=True)
    assert loose.rays.grid is None and not loose.complete and every.complete
    for other in (loose, every):
        assert np.array_equal(frame.object_hits, other.object_hits)
    assert every.object_hits.sum() == len(every.hit_t) > (frame.nearest >= 0).sum()
    # The clip plane cut some hits off: fewer than without it.
    unclipped = trace(grid_rays(camera(np.random.default_rng(0), ortho)), shapes[:0])
    assert unclipped.object_hits.sum() == 0
    far = trace(
        explicit(
            grid_rays(
                Grid(
                    grid.rows,
                    grid.cols,
                    grid.stride,
                    grid.width,
                    grid.height,
                    grid.corners,
                    grid.matrix,
                    grid.ortho,
                    near=0.5,
                )
            )
        ),
        shapes,
        complete=True,
    )
    assert far.object_hits.sum() > every.object_hits.sum()


def batched_and_alone(rays, shapes, monkeypatch):
    """The frame pass with its batches, asserted to be, figure by figure and bit for bit,
    the pass with every object on its own plan, kernel and collection; the batched one.
    The batches' pairs come a few thousand at a time, made and worked a set ahead on a
    thread (``workers.one_ahead``), so that a twin and its original, and most objects'
    neighbours, enter from different sets."""
    monkeypatch.setattr(image_pass, "AHEAD_PAIRS", 4096)
    batched = trace(rays, shapes, complete=False)
    monkeypatch.setattr(image_pass, "SMALL_BLOCK", 0)
    monkeypatch.setattr(image_pass, "SMALL_HITS", -1)  # every object's hits its own
    alone = trace(rays, shapes, complete=False)
    for name in (
        "hit_ray",
        "hit_obj",
        "hit_t",
        "hit_point",
        "hit_normal",
        "nearest",
        "candidates_per_ray",
        "candidate_objects",
        "object_hits",
    ):
        a, b = getattr(batched, name), getattr(alone, name)
        assert a.shape == b.shape and a.tobytes() == b.tobytes(), name
    return batched


@pytest.mark.parametrize("ortho", [False, True], ids=["perspective", "orthographic"])
@pytest.mark.parametrize("near", [0.0, 3.0])
def test_small_spheres_batched_are_the_bits_of_their_own_kernels(rng, monkeypatch, near, ortho):
    """Many small spheres (a scatter's) go to one batch of pixel pairs, and their hits'
    points and normals are collected a kind at a time: every figure of the frame pass is
    what each sphere's own plan, kernel and collection give, bit for bit, with big
    spheres, other kinds, ties (the same sphere twice: the
    earlier keeps the pixel), spheres across the near plane and behind the camera among
    them, and the rays clipped by a far plane (a camera inside a sphere: elsewhere)."""
    grid = camera(rng, ortho, width=320, height=180)
    grid = dataclasses.replace(grid, near=near, far=40.0)
    rays = grid_rays(grid)
    eye = grid.matrix[:3, 3]
    shapes = [
        Sphere(f"s{k}", c, r)
        for k, (c, r) in enumerate(
            zip(rng.uniform(-4, 4, (600, 3)), rng.uniform(0.05, 0.4, 600), strict=True)
        )
    ]
    shapes += [shapes[7].renamed("twin of s7"), Sphere("big", (0.5, 0, 0), 3.0)]
    shapes += [Sphere("behind", eye * 1.3, 0.5)]
    shapes += [Sphere("at the near plane", eye * (1 - 3.0 / 20), 0.5)]
    shapes += random_shapes(rng, 12, ALL_KINDS)
    batched = batched_and_alone(rays, shapes, monkeypatch)
    hit = set(batched.hit_obj.tolist())
    assert {7, 601} <= hit and len(hit) > 150
    assert 600 not in hit  # the twin loses every pixel to s7
    # The batch took most of them (its objects' plans were never made).
    monkeypatch.undo()
    run = image_pass.DepthPass(rays, shapes, "tight", Packed(shapes), rays)
    assert sum(len(js) for js, _, _ in run.batches) > 500


def scatter_frame(rng, near: float):
    """A perspective frame of 320 x 180 rays, its rays starting ``near`` along the view and
    clipped at 40, and the camera's eye."""
    grid = camera(rng, False, width=320, height=180)
    grid = dataclasses.replace(grid, near=near, far=40.0)
    return grid_rays(grid), grid.matrix[:3, 3]


def among_others(rng, rays, shapes, big, behind, at_near, monkeypatch):
    """``batched_and_alone`` on 500 small ``shapes`` with a ``big`` one and its twin, one
    ``behind`` the camera, one ``at_near`` plane, small spheres and every other kind: the
    big one hit, its twin never (it loses every pixel to the earlier), and many others."""
    assert len(shapes) == 500
    shapes += [big, big.renamed("twin of big"), behind, at_near]
    shapes += [Sphere(f"s{k}", c, 0.2) for k, c in enumerate(rng.uniform(-4, 4, (50, 3)))]
    shapes += random_shapes(rng, 12, ALL_KINDS)
    batched = batched_and_alone(rays, shapes, monkeypatch)
    hit = set(batched.hit_obj.tolist())
    assert 500 in hit and len(hit) > 150
    assert 501 not in hit
    return batched


def batch_took(rays, shapes, around) -> int:
    """How many objects of ``around``'s kind the frame pass's batches took (their plans
    never made); ``around``, round the camera, the batch does not take."""
    run = image_pass.DepthPass(rays, shapes, "tight", Packed(shapes), rays)
    kind = type(around)
    pin = pixels.pinhole_of(rays)
    balls = bounding_balls([around])
    assert not kind.frame_batch(pin, [around], np.array([[0, 10, 0, 10]]), balls).taken.any()
    return sum(len(js) for js, _, _ in run.batches if isinstance(shapes[js[0]], kind))


@pytest.mark.parametrize("near", [0.0, 3.0])
def test_small_boxes_batched_are_the_bits_of_their_own_kernels(rng, monkeypatch, near):
    """Many small boxes (a scatter of cubes, turned and sheared) go to one batch of pixel
    pairs: every figure of the frame pass is what each box's own plan and kernel give, bit
    for bit, with a big box, spheres and other kinds among them, a box twice (the earlier
    keeps the pixel), boxes across the near plane and behind the camera, and the rays
    clipped by a far plane; a box around the camera is not the batch's."""
    rays, eye = scatter_frame(rng, near)
    shapes = []
    for k in range(500):
        edges = random_rotation(rng) * rng.uniform(0.05, 0.5, 3)[:, None]
        if k % 5 == 0:
            edges = edges + rng.normal(0, 0.05, (3, 3))  # a parallelepiped
        shapes.append(Box(f"b{k}", rng.uniform(-4, 4, 3), edges))
    big = Box("big", (-1, -1, -1), np.eye(3) * 3)
    behind = Box("behind", eye * 1.3, np.eye(3) * 0.5)
    at_near = Box("at the near plane", eye * (1 - 3.0 / 20), np.eye(3) * 0.5)
    among_others(rng, rays, shapes, big, behind, at_near, monkeypatch)
    monkeypatch.undo()
    around = Box("around the camera", eye - 0.01, np.eye(3) * 0.02)
    assert batch_took(rays, shapes, around) > 400


@pytest.mark.parametrize("near", [0.0, 3.0])
def test_small_cylinders_batched_are_the_bits_of_their_own_kernels(rng, monkeypatch, near):
    """Many small cylinders (a scatter's: capped and open, every way up) go to one batch of
    pixel pairs, and their hits are collected a kind at a time: every figure of the frame
    pass is what each cylinder's own plan, kernel and collection give, bit for bit, with
    the camera beyond either cap's plane and between them, a big cylinder, a cylinder
    twice (the earlier keeps the pixel), cylinders across the near plane and behind the
    camera, and the rays clipped by a far plane; one around the camera is not the batch's."""
    rays, eye = scatter_frame(rng, near)
    shapes = []
    for k in range(500):
        c1 = rng.uniform(-4, 4, 3)
        axis = rng.normal(size=3)
        if k % 7 == 0:  # pointing at the camera: its cap faces it
            axis = eye - c1
        axis *= rng.uniform(0.1, 0.6) / np.linalg.norm(axis)
        shapes.append(Cylinder(f"c{k}", c1, c1 + axis, rng.uniform(0.05, 0.3), k % 3 != 0))
    big = Cylinder("big", (0, 0, -1.5), (0, 0, 1.5), 1.5)
    behind = Cylinder("behind", eye * 1.3, eye * 1.35, 0.5)
    at_near = Cylinder("at the near plane", eye * (1 - 3.0 / 20), eye * 0.84, 0.1)
    batched = among_others(rng, rays, shapes, big, behind, at_near, monkeypatch)
    small = batched.hit_obj < 500
    axes = np.array([shapes[j].axis for j in batched.hit_obj[small].tolist()])
    along = np.einsum("ij,ij->i", axes, batched.hit_normal[small])
    # Sides and both caps (normals along the axis, either way) among the batch's hits.
    assert (np.abs(along) < 1e-9).sum() > 1000
    assert (along > 1 - 1e-12).sum() > 100 and (along < -1 + 1e-12).sum() > 100
    monkeypatch.undo()
    around = Cylinder("around the camera", eye - 0.01, eye + 0.01, 0.02)
    assert batch_took(rays, shapes, around) > 400


def test_frame_pairs_are_each_blocks_pixels_with_their_columns_and_rows(rng):
    """frame_pairs gives every pixel of every block once, block after block and row by
    row (block_pairs' order), in batches of whole blocks, and each pair's column and row
    entries are its block's and its own column's and row's: what the batches' kernels
    gather their column and row terms by."""
    r0, c0 = rng.integers(0, 60, 400), rng.integers(0, 60, 400)
    blocks = np.stack([r0, r0 + rng.integers(0, 7, 400), c0, c0 + rng.integers(0, 9, 400)], 1)
    blocks[5] = (3, 1, 2, 9)  # rows the wrong way round: no pixel
    blocks[6] = (3, 9, 4, 4)  # no column
    area = np.maximum(blocks[:, 1] - blocks[:, 0], 0) * np.maximum(blocks[:, 3] - blocks[:, 2], 0)
    seen = []
    for p in frame_pairs(blocks, size=300):
        b = blocks[p.j]
        assert (p.rows >= b[:, 0]).all() and (p.rows < b[:, 1]).all()
        assert (p.cols >= b[:, 2]).all() and (p.cols < b[:, 3]).all()
        assert np.array_equal(p.col_cols[p.at_col], p.cols)
        assert np.array_equal(p.col_j[p.at_col], p.j)
        assert np.array_equal(p.row_rows[p.at_row], p.rows)
        assert np.array_equal(p.row_j[p.at_row], p.j)
        assert len(p.col_j) == (blocks[np.unique(p.j), 3] - blocks[np.unique(p.j), 2]).sum()
        seen.append(p.j * 10**4 + p.rows * 100 + p.cols)
    key = np.concatenate(seen)
    assert len(key) == area.sum() and (np.diff(key) > 0).all()  # each once, in order


def test_the_nearest_pair_of_each_pixel_is_the_sorts(rng):
    """Scratch.nearest picks, per pixel, the nearest pair and of equal ones the earliest
    object's, as a sort by (pixel, distance, object) does, ties included, and leaves its
    buffers as it found them."""
    n, k = 500, 20000
    pix = rng.integers(0, n, k)
    obj = rng.permutation(k)  # each (pixel, object) once
    t = rng.integers(1, 6, k).astype(float)  # many ties
    scratch = image_pass.Scratch(n)
    for _ in range(2):
        got = scratch.nearest(pix, obj, t)
        order = np.lexsort((obj, t, pix))
        first = order[np.r_[True, pix[order][1:] != pix[order][:-1]]]
        assert np.array_equal(np.sort(got), np.sort(first))
        assert np.isinf(scratch.t).all() and (scratch.obj == np.iinfo(np.int64).max).all()


def test_objects_by_class_and_their_balls_read_once_are_the_plain_ones(rng):
    """``by_class`` groups objects as a plain loop does (all of one kind, mixed kinds, a
    subset), and a Packed's bounding balls (read off its parameters where a kind can)
    are every object's ``bounding_sphere()``, bit for bit, in double and in single."""
    from addon.analytic.kinds import by_class

    mixed = random_shapes(rng, 40, ALL_KINDS)
    spheres = random_shapes(rng, 30, ("sphere",))
    for shapes in (mixed, spheres):
        for among in (None, np.flatnonzero(rng.random(len(shapes)) < 0.5)):
            at = range(len(shapes)) if among is None else among.tolist()
            plain: dict = {}
            for j in at:
                plain.setdefault(type(shapes[j]), []).append(j)
            got = by_class(shapes, among)
            assert list(got) == list(plain)  # the classes in the order first met
            assert {c: v.tolist() for c, v in got.items()} == plain
        for dtype in (np.float64, np.float32):
            centres, radii = Packed(shapes, dtype).balls()
            for j, s in enumerate(shapes):
                c, r = s.bounding_sphere()
                assert np.array_equal(centres[j], c) and radii[j] == r, (j, dtype)
    assert by_class(mixed, np.zeros(0, int)) == {}
