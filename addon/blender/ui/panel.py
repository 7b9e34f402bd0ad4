"""The sidebar tab in the 3D viewport, and the object properties section."""

from __future__ import annotations

import bpy

from ...judge.coverage import coverage_words
from ...judge.trade import panel_lines
from ...outputs.legend import legend_text
from ...outputs.overlays import CATEGORIES, CATEGORY_NAMES
from . import state
from .props import shown_categories, targets


class VIEW3D_PT_analytic_raycast(bpy.types.Panel):
    bl_label = "Analytic Raycast"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Analytic Raycast"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.analytic_raycast
        col = layout.column()
        col.prop(settings, "ray_source")
        if settings.ray_source in ("CAMERA", "VIEW", "AUTO"):
            col.prop(settings, "stride")
        elif settings.ray_source == "FILE":
            col.prop(settings, "rays_file")
        col.prop(settings, "bounds")
        col.prop(settings, "compare_with")
        row = layout.row(align=True)
        row.operator("analytic_raycast.cast", icon="PLAY")
        row.operator("analytic_raycast.bake", icon="OUTLINER_OB_MESH")
        row.operator("analytic_raycast.clear", icon="X")

        box = layout.box()
        box.label(text="Show (drawn and baked)")
        for names in (CATEGORIES[:4], CATEGORIES[4:]):
            row = box.row(align=True)
            for name in names:
                row.prop(settings, f"show_{name}", toggle=True)
        box.prop(settings, "normal_length")
        box.prop(settings, "color_mode")
        box.prop(settings, "line_width")

        box = layout.box()
        box.label(text="Mesh trade (object properties)")
        box.prop(settings, "target_gap")
        box.prop(settings, "target_normal_deg")

        run = state.get(settings.run_id)
        box = layout.box()
        box.label(text="Last run")
        if run is None:
            box.label(text="Nothing cast yet")
            return
        box.label(text=settings.summary)
        s = run.summary
        words = coverage_words(s.get("coverage"))
        if words:
            box.label(text=words[0].upper() + words[1:], icon="CHECKMARK")
            for cause in (s["coverage"] or {}).get("causes", [])[:3]:
                box.label(text=f"not checked: {cause['object']}: {cause['rays']:,} rays")
        for failure in s.get("failures", []):
            box.label(text=failure, icon="ERROR")
        if s.get("max_surface_error") is not None:
            box.label(text=f"worst surface gap {s['max_surface_error']:.3g}")
            box.label(text=f"worst normal angle {s['max_normal_error_deg']:.3g} deg")
        overlay = state.overlay(run, settings.normal_length)
        categories = shown_categories(settings)
        legend = overlay.shown_legend(categories, settings.color_mode.lower())
        if legend:
            heat = box.box()
            heat.label(text="Heat: blue (min) to red (max)", icon="COLOR")
            for line in legend_text(legend):
                heat.label(text=line)
        for layer, marks in overlay.select(categories).items():
            counts = marks.counts(layer)
            text = ", ".join(f"{counts[c]:,} {c}" for c in CATEGORY_NAMES[layer] if counts[c])
            box.label(text=f"{layer}: {text or 'none'}")


class OBJECT_PT_analytic_raycast(bpy.types.Panel):
    bl_label = "Analytic Raycast"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "object"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        obj = context.object
        if obj.type == "EMPTY":
            layout.prop(obj.analytic_raycast, "ray_source")
        run = state.get(context.scene.analytic_raycast.run_id)
        found = run.objects().get(obj.name_full) if run else None
        if found is None:
            layout.label(text="Not analysed: run Cast in the 3D view's sidebar")
            return
        if found.shape is None:
            layout.label(text="Not a primitive", icon="ERROR")
            for part in found.reason.split("; "):
                layout.label(text=part)
            return
        layout.label(text=f"Recognised: {found.shape.kind}", icon="CHECKMARK")
        for line in found.shape.describe():
            layout.label(text=line)
        if found.deviation is not None:
            box = layout.box()
            wanted = targets(context.scene.analytic_raycast)
            for line in panel_lines(found, wanted["gap"], wanted["normal_deg"]):
                box.label(text=line)


CLASSES = (VIEW3D_PT_analytic_raycast, OBJECT_PT_analytic_raycast)
