# -*- coding: utf-8 -*-
"""The "Import from JSON" flow: pick a bim.json, pick level/types, plan, write, summarise.

``import_from_json(doc, ui, config, save_config)`` is what the button calls. ``import_document``
is the part after the file is loaded and the choices are made, for any other source of a bim.json
document (such as the engine service). Neither imports Revit itself; ``writer`` does.
"""
from __future__ import division, print_function, unicode_literals

import os

from . import choices, plan, validation, writer
from .config import PlanOptions


def plan_options(picked, **overrides):
    """``PlanOptions`` for the user's picks (from ``choices.gather_choices``); tolerances default."""
    values = dict(wall_thickness_m=picked["wall_thickness_m"], level_elevation_m=picked["level_elevation_m"],
                  wall_type_name=picked["wall_type_name"], door_types=picked["door_types"],
                  window_types=picked["window_types"])
    values.update(overrides)
    return PlanOptions(**values)


def import_document(doc, bim, picked, options=None):
    """Plan and write a validated bim.json ``bim`` into Revit ``doc``; returns ``(plan, summary)``.

    Call with no transaction open (``writer.apply_plan`` opens its own group).
    """
    the_plan = plan.build_plan(bim, options or plan_options(picked))
    summary = writer.apply_plan(doc, the_plan, {
        "level": picked["level"], "wall_type": picked["wall_type"],
        "door_symbols": picked["door_symbols"], "window_symbols": picked["window_symbols"]})
    return the_plan, summary


def import_from_json(doc, ui, config, save_config):
    """The whole button: returns ``{"path", "plan", "summary"}``, or None when cancelled or refused.

    config : the pyRevit user-config section (last picks are read from and written to it)
    save_config : called once the picks are stored (``pyrevit.script.save_config``)
    """
    remembered = choices.load_remembered(config)
    path = ui.pick_file("Choose a bim.json to import", remembered.get("last_folder"))
    if not path:
        return None
    try:
        bim = validation.load_bim(path)
    except validation.BimFileError as exc:
        ui.alert("%s" % (exc,))
        return None
    picked = choices.gather_choices(ui, writer.collect_project_choices(doc), remembered)
    if picked is None:
        return None
    choices.store_remembered(config, choices.remembered_from(picked, os.path.dirname(os.path.abspath(path))))
    save_config()
    the_plan, summary = import_document(doc, bim, picked)
    return {"path": path, "plan": the_plan, "summary": summary}


def format_summary(the_plan, summary, path=None):
    """Lines of text for the pyRevit output window."""
    lines = []
    if path:
        lines.append("Imported %s" % path)
    if summary["status"] != "committed":
        lines.append("Nothing was changed: the import was rolled back (%s)." % summary["error"])
        return lines
    lines.append("Walls created: %d (%d duplicates removed)" % (summary["walls_created"], summary["duplicates_removed"]))
    lines.append("Doors placed: %d, windows placed: %d" % (summary["doors_placed"], summary["windows_placed"]))
    if summary["types_created"]:
        lines.append("New family types: %s" % ", ".join(summary["types_created"]))
    if summary["warnings_deleted"]:
        lines.append("'Walls overlap' warnings dismissed: %d" % summary["warnings_deleted"])
    for item in summary["failed"]:
        lines.append("Not created: %s %s: %s" % (item["kind"], item["id"], item["error"]))
    for item in summary["skipped"]:
        lines.append("Skipped: %s %s: %s" % (item["kind"], item["id"], item["reason"]))
    for item in the_plan["removed_walls"]:
        lines.append("Duplicate wall %s: %s" % (item["id"], item["reason"]))
    source = the_plan.get("source") or {}
    scale = source.get("scale")
    if scale:
        lines.append("Scale: %s, factor %g m per unit, uncertainty %.1f %%"
                     % (scale["method"], scale["factor"], 100.0 * scale["relative_uncertainty"]))
    return lines
