"""The report keeps full double precision: every float reads back bit for bit."""

from __future__ import annotations

import json

import numpy as np
from test_intersect import random_shapes

from addon.analytic.rays import make_rays
from addon.analytic.trace import trace
from addon.model import SceneObject
from addon.report import build_report, write_json


def test_every_float_reads_back_bit_for_bit(rng, tmp_path):
    shapes = random_shapes(rng, 8)
    o = rng.uniform(-12, 12, (300, 3)) * 10.0 ** rng.uniform(-3, 6, (300, 1))
    result = trace(make_rays(o, rng.normal(size=(300, 3))), shapes, complete=True)
    path = tmp_path / "r.json"
    write_json(path, build_report([SceneObject(s.name, s) for s in shapes], result))
    report = json.loads(path.read_text())
    assert len(report["rays"]) == 300
    hits = [h for r in report["rays"] for h in r["hits"]]
    assert len(hits) == len(result.hit_t) > 50
    assert np.array_equal([h["t"] for h in hits], result.hit_t)
    assert np.array_equal([h["point"] for h in hits], result.hit_point)
    assert np.array_equal([h["normal"] for h in hits], result.hit_normal)
    assert np.array_equal([r["origin"] for r in report["rays"]], result.rays.origins)
    params = [o["params"] for o in report["objects"]]
    for p, s in zip(params, shapes, strict=True):
        assert p == json.loads(json.dumps(s.params()))  # repr round trip of every float
