# -*- coding: utf-8 -*-
"""Apply an import plan to a Revit document: the only module that imports ``Autodesk.Revit.DB``.

The Revit modules are imported inside the functions, so this module imports anywhere (tests put a
fake ``Autodesk.Revit.DB`` in sys.modules). Every function takes the Revit ``doc`` explicitly.

``apply_plan(doc, plan, choices)`` runs in ONE TransactionGroup ("image2bim: import"): a walls
transaction, then an openings transaction (activate the family symbols, duplicate types of new
sizes, place doors and windows, set their sill heights). Call it with no transaction open. Both
transactions carry a failures preprocessor that deletes Revit's "walls overlap" warnings (measured
walls that meet or overlap slightly are expected) and lets Revit delete an element whose error
it can resolve that way. One element that fails (a wall too short for Revit, a door that does not
fit its wall) is recorded in the summary and the rest goes on; any other error rolls the whole
group back, so the document is left as it was.
"""
from __future__ import division, print_function, unicode_literals

from .units import feet_to_metres

#: Type parameters tried, in order, for a door or window type's width and height.
_WIDTH_PARAMS = ("FAMILY_WIDTH_PARAM", "DOOR_WIDTH", "WINDOW_WIDTH", "GENERIC_WIDTH")
_HEIGHT_PARAMS = ("FAMILY_HEIGHT_PARAM", "DOOR_HEIGHT", "WINDOW_HEIGHT", "GENERIC_HEIGHT")


def _db():
    from Autodesk.Revit import DB
    return DB


def element_id_value(element_id):
    """An ElementId as a Python int: ``Value`` (Revit 2024+, Int64) or ``IntegerValue`` (older)."""
    value = getattr(element_id, "Value", None)
    if value is None:
        value = element_id.IntegerValue
    return int(value)


def element_name(element):
    """An element's name; IronPython cannot read ``Name`` of some element types, so fall back on
    the type-name parameter."""
    try:
        return element.Name
    except AttributeError:
        DB = _db()
        param = element.get_Parameter(DB.BuiltInParameter.SYMBOL_NAME_PARAM)
        return param.AsString() if param is not None else ""


def _parameter(element, names):
    DB = _db()
    for name in names:
        built_in = getattr(DB.BuiltInParameter, name, None)
        param = element.get_Parameter(built_in) if built_in is not None else None
        if param is not None:
            return param
    return element.LookupParameter("Width" if "WIDTH" in names[0] else "Height")


def symbol_size_m(symbol):
    """``(width, height)`` of a door or window type, metres; None for a size it does not have."""
    sizes = []
    for names in (_WIDTH_PARAMS, _HEIGHT_PARAMS):
        param = _parameter(symbol, names)
        sizes.append(feet_to_metres(param.AsDouble()) if param is not None else None)
    return tuple(sizes)


def collect_project_choices(doc):
    """What the user can choose from in ``doc``, as plain data with the Revit elements attached.

    Returns ``{"levels": [{"name", "elevation_m", "element"}] (by elevation),
    "wall_types": [{"name", "thickness_m", "element"}], "door_families": {family name:
    [{"name", "width", "height", "element"}]}, "window_families": {...}}``, sizes in metres.
    """
    DB = _db()
    levels = [{"name": element_name(l), "elevation_m": feet_to_metres(l.Elevation), "element": l}
              for l in DB.FilteredElementCollector(doc).OfClass(DB.Level)]
    levels.sort(key=lambda item: (item["elevation_m"], item["name"]))
    basic = getattr(getattr(DB, "WallKind", None), "Basic", None)
    # Curtain and stacked walls have no single thickness and host doors differently: offered only basic ones.
    wall_types = [{"name": element_name(t), "thickness_m": feet_to_metres(t.Width), "element": t}
                  for t in DB.FilteredElementCollector(doc).OfClass(DB.WallType)
                  if basic is None or getattr(t, "Kind", basic) == basic]
    wall_types.sort(key=lambda item: item["name"])
    result = {"levels": levels, "wall_types": wall_types}
    for key, category in (("door_families", DB.BuiltInCategory.OST_Doors),
                          ("window_families", DB.BuiltInCategory.OST_Windows)):
        families = {}
        for symbol in DB.FilteredElementCollector(doc).OfClass(DB.FamilySymbol).OfCategory(category):
            width, height = symbol_size_m(symbol)
            if width is None or height is None:
                continue
            families.setdefault(element_name(symbol.Family), []).append(
                {"name": element_name(symbol), "width": width, "height": height, "element": symbol})
        for types in families.values():
            types.sort(key=lambda item: item["name"])
        result[key] = families
    return result


def _make_preprocessor(DB, state):
    """The failures preprocessor of both transactions.

    Deletes "walls overlap" warnings (measured walls that meet or overlap slightly are expected)
    and resolves errors that Revit can resolve by deleting the failing elements (a door that
    cannot cut its wall), recording them in ``state["deleted"]`` as ``(element id ints, text)``,
    so one element's failure at commit does not roll back the whole transaction.
    """
    # A .NET interface can only be subclassed once DB is imported, so the class is made here.
    class ImportFailuresPreprocessor(DB.IFailuresPreprocessor):
        def PreprocessFailures(self, failures_accessor):
            overlap = DB.BuiltInFailures.OverlapFailures.WallsOverlap.Guid
            delete = DB.FailureResolutionType.DeleteElements
            resolved = False
            for message in failures_accessor.GetFailureMessages():
                severity = message.GetSeverity()
                if severity == DB.FailureSeverity.Warning and message.GetFailureDefinitionId().Guid == overlap:
                    failures_accessor.DeleteWarning(message)
                    state["warnings_deleted"] += 1
                elif severity == DB.FailureSeverity.Error and message.HasResolutionOfType(delete):
                    state["deleted"].append(([element_id_value(i) for i in message.GetFailingElementIds()],
                                             message.GetDescriptionText()))
                    message.SetCurrentResolutionType(delete)
                    failures_accessor.ResolveFailure(message)
                    resolved = True
            if resolved:
                return DB.FailureProcessingResult.ProceedWithCommit
            return DB.FailureProcessingResult.Continue

    return ImportFailuresPreprocessor()


def _run_transaction(doc, DB, name, body, state):
    transaction = DB.Transaction(doc, name)
    options = transaction.GetFailureHandlingOptions()
    options.SetFailuresPreprocessor(_make_preprocessor(DB, state))
    transaction.SetFailureHandlingOptions(options)
    transaction.Start()
    try:
        body()
        status = transaction.Commit()
    except Exception:
        if transaction.GetStatus() == DB.TransactionStatus.Started:
            transaction.RollBack()
        raise
    if status != DB.TransactionStatus.Committed:
        raise RuntimeError("transaction '%s' did not commit (status %s)" % (name, status))


def _forget_deleted(state, plan, walls, summary):
    """Elements Revit deleted at commit to resolve an error: failed, not created."""
    by_element = dict((v, k) for k, v in summary["element_ids"].items())
    kinds = dict((w["id"], "wall") for w in plan["walls"])
    kinds.update((o["id"], o["kind"]) for o in plan["openings"])
    for element_ids, text in state["deleted"]:
        for value in element_ids:
            plan_id = by_element.get(value)
            if plan_id is None or plan_id not in summary["element_ids"]:
                continue
            del summary["element_ids"][plan_id]
            walls.pop(plan_id, None)
            summary["failed"].append({"id": plan_id, "kind": kinds[plan_id],
                                      "error": "deleted by Revit at commit: %s" % text})
    state["deleted"] = []


class _Unavailable(object):
    """A family type an opening cannot get, and why."""

    def __init__(self, reason):
        self.reason = reason


def _error_text(exc):
    return "%s: %s" % (type(exc).__name__, exc)


def apply_plan(doc, plan, choices):
    """Create the plan's walls, doors and windows in ``doc``; returns a summary dict.

    plan : from ``plan.build_plan`` (feet)
    choices : ``{"level": Level, "wall_type": WallType, "door_symbols": [FamilySymbol],
              "window_symbols": [FamilySymbol]}`` (the types of the chosen families)

    Summary: ``status`` ("committed" or "rolled_back"), ``error`` (the text of the error that
    rolled everything back, else None), ``walls_created``, ``doors_placed``, ``windows_placed``,
    ``types_created`` (names), ``failed`` ([{"id", "kind", "error"}], elements that were not
    created while the rest were), ``warnings_deleted`` (walls-overlap warnings), ``element_ids``
    ({plan id: Revit element id as int}); ``duplicates_removed`` and ``skipped`` from the plan.
    """
    DB = _db()
    from Autodesk.Revit.DB.Structure import StructuralType

    summary = {"status": None, "error": None, "failed": [], "types_created": [], "element_ids": {},
               "duplicates_removed": len(plan["removed_walls"]), "skipped": list(plan["skipped"])}
    state = {"warnings_deleted": 0, "deleted": []}
    walls = {}
    group = DB.TransactionGroup(doc, "image2bim: import")
    group.Start()
    try:
        _run_transaction(doc, DB, "image2bim: walls",
                         lambda: _create_walls(doc, DB, plan, choices, walls, summary), state)
        _forget_deleted(state, plan, walls, summary)
        _run_transaction(doc, DB, "image2bim: doors and windows",
                         lambda: _place_openings(doc, DB, StructuralType, plan, choices, walls, summary),
                         state)
        _forget_deleted(state, plan, walls, summary)
    except Exception as exc:
        group.RollBack()
        summary.update(status="rolled_back", error=_error_text(exc), element_ids={}, types_created=[],
                       failed=[], walls_created=0, doors_placed=0, windows_placed=0, warnings_deleted=0)
        return summary
    group.Assimilate()
    kinds = dict((w["id"], "wall") for w in plan["walls"])
    kinds.update((o["id"], o["kind"]) for o in plan["openings"])
    created = [kinds[i] for i in summary["element_ids"]]
    summary.update(status="committed", warnings_deleted=state["warnings_deleted"], walls_created=created.count("wall"),
                   doors_placed=created.count("door"), windows_placed=created.count("window"))
    return summary


def _create_walls(doc, DB, plan, choices, walls, summary):
    """Inside the walls transaction."""
    level, wall_type = choices["level"], choices["wall_type"]
    for wall in plan["walls"]:
        (x0, y0), (x1, y1) = wall["start_ft"], wall["end_ft"]
        z = level.Elevation
        try:
            line = DB.Line.CreateBound(DB.XYZ(x0, y0, z), DB.XYZ(x1, y1, z))
            created = DB.Wall.Create(doc, line, wall_type.Id, level.Id, float(wall["height_ft"]),
                                     float(wall["base_offset_ft"]), False, False)
        except Exception as exc:
            summary["failed"].append({"id": wall["id"], "kind": "wall", "error": _error_text(exc)})
            continue
        walls[wall["id"]] = created
        summary["element_ids"][wall["id"]] = element_id_value(created.Id)


def _resolve_types(doc, DB, plan, choices, summary):
    """{(kind, type name): FamilySymbol} for every type the openings need; makes the new sizes.
    Inside the openings transaction. A type that cannot be had maps to an ``_Unavailable``."""
    symbols = {"door": list(choices.get("door_symbols") or []),
               "window": list(choices.get("window_symbols") or [])}
    resolved = {}
    for opening in plan["openings"]:
        kind, wanted = opening["kind"], opening["family_type"]
        key = (kind, wanted["name"])
        if key in resolved:
            continue
        by_name = dict((element_name(s), s) for s in symbols[kind])
        if wanted["name"] in by_name:
            # Also a type made by an earlier import of the same size: reused, not duplicated again.
            resolved[key] = by_name[wanted["name"]]
        elif wanted["action"] == "use":
            resolved[key] = _Unavailable("the %s type '%s' is not in the chosen family" % (kind, wanted["name"]))
        else:
            base = by_name.get(wanted["base_type"]) if wanted["base_type"] else None
            if base is None:
                base = symbols[kind][0] if symbols[kind] else None
            if base is None:
                resolved[key] = _Unavailable("no %s family type to make '%s' from" % (kind, wanted["name"]))
                continue
            resolved[key] = _duplicate_type(doc, DB, base, wanted, summary)
            if not isinstance(resolved[key], _Unavailable):
                symbols[kind].append(resolved[key])
    return resolved


def _duplicate_type(doc, DB, base, wanted, summary):
    """A new type of the measured size made from ``base``, or an ``_Unavailable`` (nothing left)."""
    new = None
    try:
        new = base.Duplicate(wanted["name"])
        for names, value in ((_WIDTH_PARAMS, wanted["width_ft"]), (_HEIGHT_PARAMS, wanted["height_ft"])):
            param = _parameter(new, names)
            if param is None or param.IsReadOnly:
                doc.Delete(new.Id)
                return _Unavailable("type '%s' has no writable %s parameter" % (
                    element_name(base), "width" if names is _WIDTH_PARAMS else "height"))
            param.Set(float(value))
    except Exception as exc:
        if new is not None:
            doc.Delete(new.Id)
        return _Unavailable("could not make type '%s': %s" % (wanted["name"], _error_text(exc)))
    summary["types_created"].append(wanted["name"])
    return new


def _place_openings(doc, DB, StructuralType, plan, choices, walls, summary):
    """Inside the openings transaction."""
    level = choices["level"]
    resolved = _resolve_types(doc, DB, plan, choices, summary)
    activated = False
    for symbol in resolved.values():
        if not isinstance(symbol, _Unavailable) and not symbol.IsActive:
            symbol.Activate()
            activated = True
    if activated:
        # Geometry of a freshly activated symbol exists only after a regeneration.
        doc.Regenerate()
    for opening in plan["openings"]:
        symbol = resolved[(opening["kind"], opening["family_type"]["name"])]
        host = walls.get(opening["host"])
        if isinstance(symbol, _Unavailable):
            error = symbol.reason
        elif host is None:
            error = "host wall %s was not created" % opening["host"]
        else:
            error = None
        if error is None:
            error = _place_one(doc, DB, StructuralType, opening, symbol, host, level, summary)
        if error is not None:
            summary["failed"].append({"id": opening["id"], "kind": opening["kind"], "error": error})


def _place_one(doc, DB, StructuralType, opening, symbol, host, level, summary):
    """Place one door or window; returns None, or the error text with nothing left behind."""
    instance = None
    try:
        x, y, z = opening["insertion_point_ft"]
        instance = doc.Create.NewFamilyInstance(DB.XYZ(x, y, z), symbol, host, level,
                                                StructuralType.NonStructural)
        # Revit puts a hosted window at its type's default sill height whatever the point's z.
        sill = instance.get_Parameter(DB.BuiltInParameter.INSTANCE_SILL_HEIGHT_PARAM)
        if sill is not None and not sill.IsReadOnly:
            sill.Set(float(opening["sill_height_ft"]))
    except Exception as exc:
        if instance is not None:
            doc.Delete(instance.Id)
        return _error_text(exc)
    summary["element_ids"][opening["id"]] = element_id_value(instance.Id)
    return None
