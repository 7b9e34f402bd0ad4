"""numpy's huge pages are off while the add-on works inside Blender, and back as they were
after: each step of a modal cast, not between them; for good in the command line's own
process (memory.py)."""

from __future__ import annotations

import pytest

from addon.analytic import memory


def huge_pages_on() -> bool:
    """numpy's MADV_HUGEPAGE state now (read by setting it back as it was)."""
    switch = memory._huge_page_switch()
    state = switch(True)
    switch(state)
    return bool(state)


def test_small_pages_hold_inside_and_restore_what_was_there():
    switch = memory._huge_page_switch()
    assert switch is not None  # numpy 1.26 and 2.x have it
    for before in (True, False):
        switch(before)
        with memory.small_pages():
            assert not huge_pages_on()
        assert huge_pages_on() is before


def test_a_modal_analysis_has_small_pages_in_its_steps_only():
    switch = memory._huge_page_switch()
    switch(True)
    seen, closed = [], []

    def steps():
        try:
            for k in range(3):
                seen.append(huge_pages_on())
                yield k
            seen.append(huge_pages_on())
            return "done"
        finally:
            closed.append(True)

    wrapped = memory.each_step_as_our_work(steps())
    assert next(wrapped) == 0 and huge_pages_on()  # Blender's own work between steps
    assert next(wrapped) == 1 and huge_pages_on()
    wrapped.close()  # Esc: the analysis is dropped, its generator closed with it
    assert closed == [True] and seen == [False, False]
    wrapped = memory.each_step_as_our_work(steps())
    assert list(wrapped) == [0, 1, 2]
    try:
        next(memory.each_step_as_our_work(iter_return("value")))
    except StopIteration as stop:
        assert stop.value == "value"  # run_steps reads the analysis from it


def iter_return(value):
    return value
    yield  # a generator that returns at once


def test_the_command_line_process_turns_huge_pages_off_for_good():
    switch = memory._huge_page_switch()
    before = switch(True)
    try:
        memory.own_process()
        assert not huge_pages_on()
    finally:
        switch(before)


def test_one_blas_thread_holds_inside_and_restores_what_was_there():
    """numpy's OpenBLAS on one thread inside the block (its threads spin on the many small
    matrices of the recogniser against a busy core), the count before restored after."""
    calls = memory._blas_threads()
    if calls is None:
        pytest.skip("this numpy has no OpenBLAS of its own")
    get, put = calls
    before = get()
    put(2)
    try:
        with memory.one_blas_thread():
            assert get() == 1
        assert get() == 2
    finally:
        put(before)


def test_no_collections_holds_inside_and_restores_what_was_there():
    import gc

    was = gc.isenabled()
    try:
        for before in (True, False):
            gc.enable() if before else gc.disable()
            with memory.no_collections():
                assert not gc.isenabled()
            assert gc.isenabled() is before
        gc.enable()
        with pytest.raises(KeyError), memory.no_collections():  # an error inside: back too
            raise KeyError("x")
        assert gc.isenabled()
    finally:
        gc.enable() if was else gc.disable()


def test_recognising_leaves_nothing_in_a_cycle():
    """Refusing a mesh raises in every kind's fit; the reasons are kept as words, not as
    exceptions whose tracebacks hold the recogniser's frames (and so every caller's
    objects, a scatter's 10^6 until a collection, or for good without the collector)."""
    import gc

    import bpy

    from addon.blender.files import quiet
    from addon.blender.recognise import recognise_scene

    with quiet():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_monkey_add()  # no primitive: every fit fails
    bpy.ops.mesh.primitive_cone_add(vertices=7, location=(3, 0, 0))  # fits after a few fail
    bpy.ops.mesh.primitive_uv_sphere_add(location=(-3, 0, 0))
    scene = bpy.context.scene
    depsgraph = bpy.context.evaluated_depsgraph_get()
    was = gc.isenabled()
    gc.collect()
    gc.disable()
    gc.set_debug(gc.DEBUG_SAVEALL)
    try:
        found = recognise_scene(scene, depsgraph)
        assert sorted(o.kind for o in found) == ["cone", "sphere", "unsupported"]
        del found
        gc.collect()
        kept = [
            o for o in gc.garbage if isinstance(o, BaseException) or type(o).__name__ == "frame"
        ]
        assert kept == []
    finally:
        gc.set_debug(0)
        gc.garbage.clear()
        gc.enable() if was else gc.disable()
