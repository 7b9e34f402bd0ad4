"""`cast`'s two input files fuzzed (Hypothesis) through the command line, in-process.

Over well-formed files (every kind with random parameters, extremes among them: 1e-300,
1e300, -0.0, huge integers, NaN and Infinity as json writes them) and mutated ones
(wrong types at any key, keys missing or extra, deep nesting, empty lists, strings for
numbers, bytes that are not UTF-8, truncated JSON): no exception leaves ``main``, the
status is 0, 1 or 2, no numpy warning is raised, on 2 stderr is one line
``analytic-raycast: ...`` and nothing is written, and no file but the report appears.
The ray file's stream reader is held to json's reading of the whole file, bit for bit.

Quick runs go with every suite; the big ones (``main_only``) take FUZZ_EXAMPLES examples
each (default 750), with a fixed seed.
"""

from __future__ import annotations

import io
import json
import math
import os
import random
import struct
import tempfile
import warnings
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, currently_in_test_context, event, given, settings
from hypothesis import strategies as st

from addon.analytic.inputs import InputError, read_rays
from addon.cli import main

BIG = int(os.environ.get("FUZZ_EXAMPLES", "750"))
QUICK = 40


def fuzz(examples: int):
    return settings(
        max_examples=examples,
        derandomize=True,  # a fixed seed: the same examples every run
        database=None,  # nothing written beside the tests
        deadline=None,
        suppress_health_check=list(HealthCheck),
        print_blob=False,
    )


# -- running cast --------------------------------------------------------------------


def cast(prims: bytes, rays: bytes) -> tuple[int, str, dict | None]:
    """``cast`` on the two files, in a fresh folder; checks what every run must hold and
    returns the status, stderr and the report (None on bad input)."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        p, r, out = folder / "p.json", folder / "r.json", folder / "out.json"
        p.write_bytes(prims)
        r.write_bytes(rays)
        before = sorted(os.listdir(folder))
        err = io.StringIO()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with redirect_stderr(err), redirect_stdout(io.StringIO()):
                status = main(["cast", str(p), "--rays", str(r), "--report", str(out)])
        text = err.getvalue()
        assert status in (0, 1, 2), (status, text)
        noisy = (RuntimeWarning, DeprecationWarning)  # numpy's, or its fromstring's
        numpy_warnings = [str(w.message) for w in caught if issubclass(w.category, noisy)]
        assert not numpy_warnings and "Warning" not in text, (numpy_warnings, text)
        after = sorted(os.listdir(folder))
        report = None
        if status == 2:
            lines = text.splitlines()
            assert len(lines) == 1 and lines[0].startswith("analytic-raycast: "), text
            assert after == before, "nothing written on bad input"
        else:
            assert after == sorted([*before, "out.json"]), after
            report = json.loads(out.read_text())
            for ray in report["rays"]:  # JSON null: a NaN the report could not write
                for hit in ray["hits"]:
                    assert None not in hit["point"] + hit["normal"] + [hit["t"]], hit
        if currently_in_test_context():  # --hypothesis-show-statistics counts them
            event(f"status {status}")
        return status, text, report


# -- well-formed files ---------------------------------------------------------------

EXTREMES = [
    0.0,
    -0.0,
    1e-300,
    -1e-300,
    1e300,
    -1e300,
    1e-100,
    1e100,
    -1e100,
    1.5e-100,
    9.99e99,
    5e-324,
    1.7976931348623157e308,
    1e-200,
    1e200,
    1e-160,
    1e160,
    math.nan,
    math.inf,
    -math.inf,
]
SMALL = st.floats(-20, 20) | st.integers(-20, 20)
EXTREME = (
    st.sampled_from(EXTREMES)
    | st.integers(-(10**400), 10**400)
    | st.integers(-(2**70), 2**70)
    | st.floats()
)
NUMBER = st.one_of(SMALL, SMALL, SMALL, EXTREME)  # three in four small
POSITIVE = st.one_of(st.floats(0.05, 20), st.floats(0.05, 20), EXTREME)
# Valid by construction at any scale the README supports: 1e-99 to 1e99.
SCALE = st.floats(-99, 98).map(lambda e: 10.0**e)


def vector(number=NUMBER):
    return st.lists(number, min_size=3, max_size=3)


def vectors(count: int, number=NUMBER):
    return st.lists(vector(number), min_size=count, max_size=count)


def shape(kind: str, required: dict, optional: dict | None = None):
    return st.fixed_dictionaries({"kind": st.just(kind), **required}, optional=optional)


CAPPED = {"capped": st.booleans()}
KINDS = {
    "sphere": shape("sphere", {"center": vector(), "radius": POSITIVE}),
    "ellipsoid": shape("ellipsoid", {"center": vector(), "axes": vectors(3)}),
    "cylinder": shape("cylinder", {"c1": vector(), "c2": vector(), "radius": POSITIVE}, CAPPED)
    | shape("cylinder", {"c1": vector(), "c2": vector(), "section": vectors(2)}, CAPPED),
    "cone": shape(
        "cone",
        {"c1": vector(), "c2": vector(), "radius1": POSITIVE, "radius2": st.just(0) | POSITIVE},
        CAPPED,
    )
    | shape(
        "cone",
        {"c1": vector(), "c2": vector(), "section": vectors(2), "ratio": st.floats(0, 1) | EXTREME},
        CAPPED,
    ),
    "box": shape("box", {"apex": vector(), "edges": vectors(3)}),
    "plane": shape("plane", {"apex": vector(), "edges": vectors(2)}),
    "disc": shape("disc", {"center": vector(), "normal": vector(), "radius": POSITIVE})
    | shape("disc", {"center": vector(), "section": vectors(2)}),
}


@st.composite
def scaled_scene(draw) -> tuple[list[dict], list[dict]]:
    """Primitives of every kind that are valid at a scale s from 1e-99 to 1e99 about a
    point up to 1e99 from the origin, and rays aimed at them."""
    s = draw(SCALE)
    # About the origin, or as far from it as the scale allows (objects 1e-8 of their
    # distance, rays from 10 sizes away), or anywhere (often too far to tell apart).
    far = draw(st.sampled_from([0.0, 1.0, 1e8]) | SCALE.map(lambda x: x / s))
    at = np.array(draw(vector(st.floats(-1, 1)))) * min(s * far, 1e99)
    turn = np.linalg.qr(np.array(draw(vectors(3, st.floats(-1, 1)))) + 3 * np.eye(3))[0]
    e1, e2, e3 = (turn * s).tolist()
    c = at.tolist()
    c2 = (at + 2 * s * turn[2]).tolist()
    objects = [
        {"kind": "sphere", "center": c, "radius": s},
        {"kind": "ellipsoid", "center": c, "axes": [e1, (np.array(e2) / 2).tolist(), e3]},
        {"kind": "cylinder", "c1": c, "c2": c2, "radius": s / 2, "capped": draw(st.booleans())},
        {"kind": "cylinder", "c1": c, "c2": c2, "section": [e1, (np.array(e2) * 3).tolist()]},
        {
            "kind": "cone",
            "c1": c,
            "c2": c2,
            "radius1": s,
            "radius2": draw(st.sampled_from([0, s / 3])),
        },
        {"kind": "cone", "c1": c, "c2": c2, "section": [e1, e2], "ratio": 0.5},
        {"kind": "box", "apex": c, "edges": [e1, e2, e3]},
        {"kind": "plane", "apex": c, "edges": [e1, e2]},
        {"kind": "disc", "center": c, "normal": e3, "radius": s},
        {"kind": "disc", "center": c, "section": [e1, (np.array(e2) / 4).tolist()]},
    ]
    chosen = draw(st.lists(st.sampled_from(objects), min_size=1, max_size=4))
    rays = []
    for _ in range(draw(st.integers(1, 6))):
        aim = at + s * np.array(draw(vector(st.floats(-1.5, 1.5))))
        start = aim + 10 * s * np.array(draw(vector(st.floats(-1, 1) | st.just(0.0))))
        if not np.any(aim - start):
            start = aim - 10 * s * turn[2]
        rays.append({"origin": start.tolist(), "direction": (aim - start).tolist()})
    return chosen, rays


@st.composite
def named(draw, objects: list[dict]) -> dict:
    """The objects under names: mostly o0, o1, ..., now and then any text (a name used
    twice, an empty one, line breaks and control characters)."""
    out = []
    for i, obj in enumerate(objects):
        name = draw(st.one_of(*[st.just(f"o{i}")] * 5, st.text(max_size=6)))
        out.append({"name": name, **obj})
    return {"objects": out}


@st.composite
def well_formed_primitives(draw) -> dict:
    if draw(st.booleans()):
        objects, _ = draw(scaled_scene())
    else:
        objects = draw(st.lists(st.one_of(*KINDS.values()), max_size=4))
    return draw(named(objects))


RAY = st.fixed_dictionaries({"origin": vector(), "direction": vector()})


@st.composite
def well_formed_rays(draw) -> dict:
    if draw(st.booleans()):
        _, rays = draw(scaled_scene())
    else:
        rays = draw(st.lists(RAY, min_size=1, max_size=8))
    rays = [dict(reversed(list(r.items()))) if draw(st.booleans()) else r for r in rays]
    if draw(st.integers(0, 5)) == 0:  # an extra key: the entry goes to json
        rays[draw(st.integers(0, len(rays) - 1))]["name"] = draw(st.text(max_size=3))
    return {"rays": rays}


# -- serialising and mutating --------------------------------------------------------

RAW = [
    "NaN",
    "Infinity",
    "-Infinity",
    "1e400",
    "-1e400",
    "-0",
    "-0.0",
    "1" + "0" * 400,
    "1" * 5000,
    "01",
    ".5",
    "+1",
    "1.",
    "1e",
    "-",
    "tru",
    "nul",
    '"\\ud800"',
    "1E5",
    "1e-5",
    "[" * 3000 + "]" * 3000,
    "[" * 120 + "1" + "]" * 120,
    '{"a": ' * 60 + "1" + "}" * 60,
    "[]",
    "{}",
    '""',
    "true",
    "false",
    "null",
    '"1.5"',
    '"sphere"',
    "[1, 2]",
    "[1, 2, 3, 4]",
    "[[1, 2, 3]]",
    '[1, "2", 3]',
    "[true, false, null]",
    "[1e400, 0, 0]",
    "[0, 0, 0]",
    "[NaN, 0, 1]",
    '[1, 2, 3] "x"',
    "[1 2 3]",
    "[1,,2,3]",
    "[1, 2, 3,]",
]
WRONG = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=5),
    st.lists(st.integers(-3, 3), max_size=4),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    NUMBER,
    st.sampled_from(["1.5", "sphere", "", "origin"]),
)
# Bytes spliced in: not UTF-8 (a stray continuation byte, a cut sequence, a surrogate),
# NUL, a byte-order mark in the middle, JSON's own punctuation.
JUNK = [
    b"\xff",
    b"\xc3",
    b"\xed\xa0\x80",
    b"\x00",
    b"\xef\xbb\xbf",
    b",",
    b"]",
    b"}",
    b"{",
    b'"',
    b" \t\n",
]
FORMATS = [
    {},
    {"separators": (",", ":")},
    {"indent": 1},
    {"indent": "\t"},
    {"separators": (" ,\r\n", " :  ")},
]


def placed(value):
    """Every (parent, key) in a JSON value, the value itself as (None, None)."""
    out = [(None, None)]
    todo = [value]
    while todo:
        v = todo.pop()
        items = v.items() if isinstance(v, dict) else enumerate(v) if isinstance(v, list) else ()
        for k, child in items:
            out.append((v, k))
            todo.append(child)
    return out


@st.composite
def serialised(draw, values, mutate: bool) -> bytes:
    """A JSON value written as json.dumps writes it (NaN, Infinity), in one of several
    layouts; mutated: with wrong values at any key, keys dropped or added, raw text no
    json.dumps writes, and then its bytes cut, spliced or made not UTF-8."""
    value = draw(values)
    raw: dict[str, str] = {}
    if mutate:
        for _ in range(draw(st.integers(1, 3))):
            parent, key = draw(st.sampled_from(placed(value)))
            if parent is None:
                value = draw(WRONG) if draw(st.integers(0, 4)) == 0 else value
                continue
            op = draw(st.sampled_from(["wrong", "raw", "drop", "extra", "empty", "nest"]))
            if op == "wrong":
                parent[key] = draw(WRONG)
            elif op == "raw":
                marker = f"\x00raw{len(raw)}"
                raw[json.dumps(marker)] = draw(st.sampled_from(RAW))
                parent[key] = marker
            elif op == "drop":
                del parent[key]
            elif op == "extra" and isinstance(parent, dict):
                parent[draw(st.sampled_from(["kind", "name", "x", "origin", "rays"]))] = draw(WRONG)
            elif op == "empty":
                parent[key] = [] if draw(st.booleans()) else {}
            elif op == "nest":
                parent[key] = [parent[key]] * draw(st.integers(1, 3))
    text = json.dumps(value, allow_nan=True, **draw(st.sampled_from(FORMATS)))
    for marker, replacement in raw.items():
        text = text.replace(marker, replacement)
    data = text.encode()
    if mutate and draw(st.integers(0, 2)) == 0:
        at = draw(st.integers(0, len(data)))
        op = draw(st.sampled_from(["cut", "insert", "delete", "double"]))
        if op == "cut":
            data = data[:at]
        elif op == "insert":
            junk = draw(st.sampled_from(JUNK) | st.binary(max_size=4))
            data = data[:at] + junk + data[at:]
        elif op == "delete":
            data = data[:at] + data[at + draw(st.integers(1, 8)) :]
        else:
            data = data[:at] + data[max(0, at - 8) :]
    if draw(st.integers(0, 9)) == 0:
        data = b"\xef\xbb\xbf" + data  # a byte-order mark is fine
    return data


PRIMS = {
    "objects": [
        {"name": "S", "kind": "sphere", "center": [0, 0, 0], "radius": 1},
        {
            "name": "B",
            "kind": "box",
            "apex": [2, -1, -1],
            "edges": [[1, 0, 0], [0, 2, 0], [0, 0, 2]],
        },
    ]
}
RAYS = {
    "rays": [
        {"origin": [0.1, 0.2, -5], "direction": [0, 0, 1]},
        {"origin": [-5, 0, 0.5], "direction": [1, 0, 0.01]},
    ]
}


def primitives_case(mutate: bool):
    return st.tuples(
        serialised(well_formed_primitives(), mutate), st.just(json.dumps(RAYS).encode())
    )


def rays_case(mutate: bool):
    return st.tuples(st.just(json.dumps(PRIMS).encode()), serialised(well_formed_rays(), mutate))


def both_case():
    """A scene and its rays, both well-formed, at any scale."""
    return scaled_scene().flatmap(
        lambda scene: st.tuples(
            named(scene[0]).map(lambda d: json.dumps(d).encode()),
            st.just(json.dumps({"rays": scene[1]}).encode()),
        )
    )


def fuzz_cast(case, examples: int):
    @fuzz(examples)
    @given(case)
    def test(files):
        cast(*files)

    return test


test_fuzz_primitives = fuzz_cast(primitives_case(False), QUICK)
test_fuzz_mutated_primitives = fuzz_cast(primitives_case(True), QUICK)
test_fuzz_rays = fuzz_cast(rays_case(False), QUICK)
test_fuzz_mutated_rays = fuzz_cast(rays_case(True), QUICK)
test_fuzz_scenes = fuzz_cast(both_case(), QUICK)
test_fuzz_primitives_big = pytest.mark.main_only(fuzz_cast(primitives_case(False), BIG))
test_fuzz_mutated_primitives_big = pytest.mark.main_only(fuzz_cast(primitives_case(True), BIG))
test_fuzz_rays_big = pytest.mark.main_only(fuzz_cast(rays_case(False), BIG))
test_fuzz_mutated_rays_big = pytest.mark.main_only(fuzz_cast(rays_case(True), BIG))
test_fuzz_scenes_big = pytest.mark.main_only(fuzz_cast(both_case(), BIG))


# -- the ray file's stream against json's whole file ---------------------------------


def read_by_json(data: bytes) -> tuple[np.ndarray, np.ndarray] | None:
    """The rays a file holds as json.loads of the whole file reads them (the reading the
    stream stands in for), or None if it is not a good ray file."""
    try:
        value = json.loads(data.decode("utf-8-sig"))
    except (ValueError, RecursionError):
        return None
    if not isinstance(value, dict) or not isinstance(value.get("rays"), list):
        return None
    origins, directions = [], []
    for ray in value["rays"]:
        if not isinstance(ray, dict):
            return None
        o, d = ray.get("origin"), ray.get("direction")
        for v in (o, d):
            if not (
                isinstance(v, list) and len(v) == 3 and all(type(c) in (int, float) for c in v)
            ):
                return None
        try:
            o, d = [float(c) for c in o], [float(c) for c in d]
        except OverflowError:
            return None
        if not (all(map(math.isfinite, o + d)) and max(map(abs, o)) <= 1e100 and any(d)):
            return None
        origins.append(o)
        directions.append(d)
    if not origins:
        return None
    return np.array(origins), np.array(directions)


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.all(a.view(np.uint64) == b.view(np.uint64)))


def check_stream(data: bytes, block: int) -> None:
    expect = read_by_json(data)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "rays.json"
        path.write_bytes(data)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                rays = read_rays(path, block=block)
        except InputError as err:
            assert expect is None, f"refused a good file: {err}"
            assert len(str(err).splitlines()) == 1
            return
    assert expect is not None, "took a bad file"
    assert same_bits(
        rays.o if rays.o.shape[1] > 1 else np.tile(rays.o, len(expect[0])), expect[0].T
    )
    given_d = rays.given_d if rays.given_d.shape[1] > 1 else np.tile(rays.given_d, len(expect[1]))
    assert same_bits(given_d, expect[1].T)


@st.composite
def many_rays(draw) -> dict:
    """Up to 60 rays, so that the stream's runs cross its blocks."""
    ray = st.fixed_dictionaries({"origin": vector(SMALL), "direction": vector(SMALL)})
    rays = draw(st.lists(ray, min_size=1, max_size=60))
    return {"rays": [dict(reversed(list(r.items()))) if draw(st.booleans()) else r for r in rays]}


STREAM_CASES = st.one_of(
    serialised(well_formed_rays(), False),
    serialised(well_formed_rays(), True),
    serialised(many_rays(), False),
    serialised(many_rays(), True),
)
BLOCKS = st.sampled_from([1, 2, 7, 64, 1000, 1 << 24])


@fuzz(4 * QUICK)
@given(STREAM_CASES, BLOCKS)
def test_the_ray_stream_reads_what_json_reads(data, block):
    check_stream(data, block)


@pytest.mark.main_only
@fuzz(2 * BIG)
@given(STREAM_CASES, BLOCKS)
def test_the_ray_stream_reads_what_json_reads_big(data, block):
    check_stream(data, block)


# -- plain tests -----------------------------------------------------------------------


def random_doubles(rng: random.Random, n: int, limit: float) -> list[float]:
    """Doubles of random bits (every exponent, subnormals too), finite, |x| <= limit."""
    out = []
    while len(out) < n:
        x = struct.unpack("<d", struct.pack("<Q", rng.getrandbits(64)))[0]
        if math.isfinite(x) and abs(x) <= limit:
            out.append(x)
    return out


def test_every_coordinate_reads_back_bit_for_bit(tmp_path):
    """Random doubles written with repr, in every layout the stream reads fast and some
    it leaves to json, in blocks of every size: each reads back as float() of its text."""
    rng = random.Random(20261224)
    n = 3000
    origins = np.array(random_doubles(rng, 3 * n, 1e100)).reshape(n, 3)
    directions = np.array(random_doubles(rng, 3 * n, math.inf)).reshape(n, 3)
    directions[~directions.any(axis=1)] = 1.0
    entries = []
    for i, (o, d) in enumerate(zip(origins.tolist(), directions.tolist(), strict=True)):
        o_text, d_text = (", ".join(map(repr, v)) for v in (o, d))
        form = i % 4
        if form == 0:
            entries.append(f'{{"origin": [{o_text}], "direction": [{d_text}]}}')
        elif form == 1:
            entries.append(f'{{ "direction" :[ {d_text} ] ,\n\t"origin":[{o_text}]}}')
        elif form == 2:
            entries.append(f'{{"origin":[{o_text}],"direction":[{d_text}]}}'.replace(" ", ""))
        else:  # an extra key: json reads it
            entries.append(f'{{"origin": [{o_text}], "id": {i}, "direction": [{d_text}]}}')
    path = tmp_path / "rays.json"
    path.write_text('{"rays": [\n' + ",\n".join(entries) + "\n]}\n")
    for block in (1 << 24, 4096, 333):
        rays = read_rays(path, block=block)
        assert same_bits(rays.o, origins.T)
        assert same_bits(rays.given_d, directions.T)


def test_a_ray_file_larger_than_a_block_reads_as_json_does(tmp_path):
    """200,000 rays (some 25 MB): runs meet the edge of the 16 MiB block, and the one bad
    entry past it is named."""
    rng = np.random.default_rng(7)
    o = rng.normal(size=(200_000, 3)) * 1e3
    d = rng.normal(size=(200_000, 3))
    text = ",\n".join(
        f'{{"origin": [{a!r}, {b!r}, {c!r}], "direction": [{x!r}, {y!r}, {z!r}]}}'
        for (a, b, c), (x, y, z) in zip(o.tolist(), d.tolist(), strict=True)
    )
    path = tmp_path / "rays.json"
    path.write_text('{"rays": [' + text + "]}")
    rays = read_rays(path)
    assert same_bits(rays.o, o.T) and same_bits(rays.given_d, d.T)
    bad = text.replace(f"{float(d[150_001, 0])!r}, ", "1e400, ", 1)
    path.write_text('{"rays": [' + bad + "]}")
    with pytest.raises(InputError, match=r"ray 150001 direction is not finite: \[inf, "):
        read_rays(path)


# -- regressions: what the fuzzer found (and the issue's own cases) ------------------


def objects(*objs: dict) -> bytes:
    return json.dumps({"objects": [{"name": f"o{i}", **o} for i, o in enumerate(objs)]}).encode()


def rays(*pairs) -> bytes:
    return json.dumps({"rays": [{"origin": o, "direction": d} for o, d in pairs]}).encode()


ANY_RAYS = json.dumps(RAYS).encode()


@pytest.mark.parametrize("kind", [[1, 2], {}, [], None, 7, True])
def test_a_kind_that_is_not_a_string_is_named(kind):
    status, text, _ = cast(objects({"kind": kind, "center": [0, 0, 0], "radius": 1}), ANY_RAYS)
    assert status == 2 and f"kind must be a string, got {json.dumps(kind)} (sphere," in text


@pytest.mark.parametrize(
    "obj, words",
    [
        (
            {"kind": "disc", "center": [0, 0, 0], "normal": [1e-200, 1e-200, 0], "radius": 1},
            "normal's length 1.41421e-200 is outside the supported range (1e-100 to 1e+100)",
        ),
        (
            {"kind": "box", "apex": [0, 0, 0], "edges": [[1e300, 0, 0], [0, 1, 0], [0, 0, 1]]},
            "edge 1's length 1e+300 is outside the supported range",
        ),
        (
            {"kind": "plane", "apex": [0, 0, 0], "edges": [[0, 1, 0], [1e300, 0, 0]]},
            "edges 2's length 1e+300 is outside the supported range",
        ),
        (
            {
                "kind": "ellipsoid",
                "center": [0, 0, 0],
                "axes": [[1e-200, 0, 0], [0, 1e-200, 0], [0, 0, 1e-200]],
            },
            "axes 1's length 1e-200 is outside the supported range",
        ),
        (
            {"kind": "cylinder", "c1": [0, 0, 0], "c2": [0, 0, 1e-300], "radius": 1},
            "height (|c2 - c1|) 1e-300 is outside the supported range",
        ),
        (
            {
                "kind": "cylinder",
                "c1": [0, 0, 0],
                "c2": [0, 0, 1],
                "section": [[1e-300, 0, 0], [0, 1, 0]],
            },
            "section 1's length 1e-300 is outside the supported range",
        ),
        (
            {"kind": "cone", "c1": [0, 0, 0], "c2": [0, 0, 1], "radius1": 1, "radius2": 1e300},
            "radius2 1e+300 is outside the supported range",
        ),
        (
            {"kind": "disc", "center": [0, 0, 0], "section": [[1e-200, 0, 0], [0, 1e-200, 0]]},
            "section 1's length 1e-200 is outside the supported range",
        ),
    ],
)
def test_parameters_out_of_range_are_refused_by_their_real_cause(obj, words):
    """Lengths whose squares leave the doubles were refused as "edges must be finite",
    "got 0.0" or "c1 and c2 must differ", or after numpy's overflow warnings."""
    status, text, _ = cast(objects(obj), ANY_RAYS)
    assert status == 2 and words in text, text


def first_hit(report: dict, ray: int = 0) -> dict:
    hit = report["rays"][ray]["hits"][0]
    assert all(map(math.isfinite, hit["point"] + hit["normal"])), hit
    assert math.isclose(math.hypot(*hit["normal"]), 1.0, rel_tol=1e-12), hit
    return hit


def test_flat_shapes_whose_normals_square_out_of_range_are_cast():
    """Edges of 1e78 span a normal 1e156 long, a disc of radius 1e-99 one 1e-198 long:
    its square overflowed (a warning, then "its axes span no volume") or underflowed (a
    warning, NaN axes, exit 0)."""
    plane = {"kind": "plane", "apex": [0, 0, 0], "edges": [[1e78, 0, 0], [0, 1e78, 0]]}
    status, _, report = cast(objects(plane), rays(([1, 1, -5], [0, 0, 1])))
    assert status == 0 and first_hit(report)["normal"] == [0.0, 0.0, -1.0]
    disc = {"kind": "disc", "center": [0, 0, 0], "normal": [0, 0, 1], "radius": 1e-99}
    status, _, report = cast(objects(disc), rays(([1e-100, 0, -1e-98], [0, 0, 1])))
    assert status == 0 and first_hit(report)["normal"] == [0.0, 0.0, -1.0]


def test_a_huge_ellipsoid_is_culled_without_overflow():
    """Semi-axes of 1e78: the determinant of its projected shape (1e312) overflowed."""
    big = {
        "kind": "ellipsoid",
        "center": [0, 0, 0],
        "axes": [[1e78, 0, 0], [0, 5e77, 0], [0, 0, 1e78]],
    }
    status, _, report = cast(objects(big), rays(([0, 0, -1e79], [0, 0, 1e79])))
    assert status == 0 and first_hit(report)["t"] == pytest.approx(9e78)


@pytest.mark.parametrize(
    "obj",
    [
        {"kind": "sphere", "center": [0, 0, 0], "radius": 1},
        {"kind": "ellipsoid", "center": [0, 0, 0], "axes": [[1, 0, 0], [0, 0.5, 0], [0, 0, 1]]},
        {"kind": "cylinder", "c1": [0, 0, -1], "c2": [0, 0, 1], "radius": 1},
        {
            "kind": "cylinder",
            "c1": [0, 0, -1],
            "c2": [0, 0, 1],
            "section": [[1, 0, 0], [0, 0.5, 0]],
        },
    ],
)
def test_a_hit_rounded_onto_the_centre_still_has_a_normal(obj):
    """A ray from 1e16 away (2^53 radii): its hit point rounds to the centre (or onto a
    cylinder's axis), where the normal was 0 / 0: numpy's warning, or NaN in the report
    (null)."""
    status, _, report = cast(objects(obj), rays(([-1e16, 0, 0], [1e16, 0, 0])))
    assert status == 0
    first_hit(report)


def test_a_block_that_ends_on_a_comma():
    """The fuzzer's: with blocks of 64 bytes one ended just after the comma between two
    entries, and the space that followed was taken for an entry."""
    data = (
        b'{"rays": [{"origin": [0.0, 1.4606025912600593, 0], "direction": [1.139633686572644, '
        b'4.62980984747545, -2.488603480589996e-264]}, {"origin": [0.0, 0.0, 0.0], '
        b'"direction": [0.0, 0.0, 1.0]}]}'
    )
    for block in (1, 7, 64, 100, 1 << 24):
        check_stream(data, block)


def test_a_disc_seen_exactly_edge_on():
    """The fuzzer's, against this change's first cull of huge ellipses: the projected
    shape tested on scaled semi-axes, inverted unscaled; edge-on, one was singular and the
    other not (LinAlgError out of main)."""
    a = [-0.9993628543475497, 0.03531305566902176, 0.0051839608057008026]
    b = [-0.008922882628103123, -0.24719138968315224, -0.03628772563990561]
    disc = {"kind": "disc", "center": [0, 0, 0], "section": [a, b]}
    status, _, report = cast(objects(disc), rays(([10, 0, 0], [-10, 0, 0])))
    assert status == 0 and report["summary"]["hits"] == 1
