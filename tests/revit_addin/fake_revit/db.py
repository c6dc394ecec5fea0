# -*- coding: utf-8 -*-
"""Fake ``Autodesk.Revit.DB``: documents, transactions, walls, family symbols, failure handling.

Lengths are decimal feet, as in Revit. Rules enforced (the real API's):
- every element change (create, delete, activate, duplicate, parameter set, regenerate) needs a
  started transaction on the document, else ``ModificationOutsideTransactionException``;
- ``Wall.Create`` is called with exactly the 8 arguments (doc, curve, wallTypeId, levelId, height,
  offset, flip, structural) of the right types; ``Document.Create.NewFamilyInstance`` with exactly
  (XYZ, FamilySymbol, host Element, Level, StructuralType);
- an inactive ``FamilySymbol`` cannot be placed;
- ``Line.CreateBound`` refuses a line shorter than the short-curve tolerance (1/256 ft... 0.00256 ft);
- ``ElementId`` has ``Value`` (Int64, Revit 2024+) and no ``IntegerValue``;
- a wall whose location line overlaps an existing wall's posts the "walls overlap" warning, which
  a transaction's failures preprocessor may delete; what is left is in ``Document.shown_warnings``.
- a door or window wider than its host wall posts an error at commit that the preprocessor may
  resolve by deleting the instance; an error left unresolved rolls the transaction back.
Tests reach in through ``Document.fail_regenerate`` and ``Document.fail_commit`` to make an
unexpected error happen.
"""
from __future__ import division, print_function, unicode_literals

import math

from .exceptions import (ArgumentException, ArgumentsInconsistentException, InvalidOperationException,
                         ModificationOutsideTransactionException)

SHORT_CURVE_TOLERANCE_FT = 0.00256


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _require(condition, message):
    if not condition:
        raise ArgumentException(message)


class ElementId(object):
    def __init__(self, value):
        self._value = int(value)

    @property
    def Value(self):
        return self._value

    def __eq__(self, other):
        return isinstance(other, ElementId) and other._value == self._value

    def __ne__(self, other):
        return not self == other

    def __hash__(self):
        return hash(self._value)

    def __repr__(self):
        return "ElementId(%d)" % self._value


ElementId.InvalidElementId = ElementId(-1)


class XYZ(object):
    def __init__(self, x, y, z):
        for v in (x, y, z):
            _require(_is_number(v), "XYZ takes numbers")
        self.X, self.Y, self.Z = float(x), float(y), float(z)

    def DistanceTo(self, other):
        return math.sqrt((self.X - other.X) ** 2 + (self.Y - other.Y) ** 2 + (self.Z - other.Z) ** 2)


class Curve(object):
    pass


class Line(Curve):
    def __init__(self, p0, p1):
        self._p = (p0, p1)

    @staticmethod
    def CreateBound(*args):
        _require(len(args) == 2, "Line.CreateBound takes 2 arguments, got %d" % len(args))
        p0, p1 = args
        _require(isinstance(p0, XYZ) and isinstance(p1, XYZ), "Line.CreateBound takes two XYZ")
        if p0.DistanceTo(p1) < SHORT_CURVE_TOLERANCE_FT:
            raise ArgumentsInconsistentException("Curve length is too small for Revit's tolerance.")
        return Line(p0, p1)

    def GetEndPoint(self, index):
        return self._p[index]

    @property
    def Length(self):
        return self._p[0].DistanceTo(self._p[1])


class LocationCurve(object):
    def __init__(self, curve):
        self.Curve = curve


class LocationPoint(object):
    def __init__(self, point):
        self.Point = point


class BuiltInParameter(object):
    INSTANCE_SILL_HEIGHT_PARAM = "INSTANCE_SILL_HEIGHT_PARAM"
    FAMILY_WIDTH_PARAM = "FAMILY_WIDTH_PARAM"
    FAMILY_HEIGHT_PARAM = "FAMILY_HEIGHT_PARAM"
    DOOR_WIDTH = "DOOR_WIDTH"
    DOOR_HEIGHT = "DOOR_HEIGHT"
    WINDOW_WIDTH = "WINDOW_WIDTH"
    WINDOW_HEIGHT = "WINDOW_HEIGHT"
    GENERIC_WIDTH = "GENERIC_WIDTH"
    GENERIC_HEIGHT = "GENERIC_HEIGHT"
    SYMBOL_NAME_PARAM = "SYMBOL_NAME_PARAM"
    WALL_USER_HEIGHT_PARAM = "WALL_USER_HEIGHT_PARAM"
    WALL_BASE_OFFSET = "WALL_BASE_OFFSET"


class BuiltInCategory(object):
    OST_Walls = "OST_Walls"
    OST_Doors = "OST_Doors"
    OST_Windows = "OST_Windows"


class StructuralType(object):
    NonStructural = "NonStructural"
    Column = "Column"


class TransactionStatus(object):
    Uninitialized = "Uninitialized"
    Started = "Started"
    Committed = "Committed"
    RolledBack = "RolledBack"


class Parameter(object):
    def __init__(self, element, value, read_only=False):
        self._element = element
        self._value = value
        self.IsReadOnly = read_only

    def AsDouble(self):
        return float(self._value)

    def AsString(self):
        return self._value

    def Set(self, value):
        doc = self._element.Document
        doc._check_modifiable()
        if self.IsReadOnly:
            raise InvalidOperationException("The parameter is read-only.")
        _require(_is_number(value) or isinstance(value, type("")), "Parameter.Set takes a number or text")
        old = self._value
        self._value = value
        doc._log(lambda: setattr(self, "_value", old))
        return True


class Element(object):
    category = None

    def __init__(self, doc, name=""):
        self.Document = doc
        self.Name = name
        self.Id = None
        self._params = {}

    def get_Parameter(self, built_in):
        return self._params.get(built_in)

    def LookupParameter(self, name):
        return self._params.get(name)

    def _set_param(self, key, value, read_only=False):
        self._params[key] = Parameter(self, value, read_only)


class Level(Element):
    def __init__(self, doc, name, elevation_ft):
        Element.__init__(self, doc, name)
        self.Elevation = float(elevation_ft)


class ElementType(Element):
    pass


class WallType(ElementType):
    category = BuiltInCategory.OST_Walls

    def __init__(self, doc, name, width_ft):
        ElementType.__init__(self, doc, name)
        self.Width = float(width_ft)


class Family(Element):
    def __init__(self, doc, name, category):
        Element.__init__(self, doc, name)
        self.category = category
        self._symbol_ids = []

    def GetFamilySymbolIds(self):
        return list(self._symbol_ids)


class FamilySymbol(ElementType):
    def __init__(self, doc, family, name, width_ft, height_ft, active=False):
        ElementType.__init__(self, doc, name)
        self.Family = family
        self.category = family.category
        self._active = active
        self._set_param(BuiltInParameter.FAMILY_WIDTH_PARAM, float(width_ft))
        self._set_param(BuiltInParameter.FAMILY_HEIGHT_PARAM, float(height_ft))
        self._set_param(BuiltInParameter.SYMBOL_NAME_PARAM, name, read_only=True)

    @property
    def IsActive(self):
        return self._active

    def Activate(self):
        self.Document._check_modifiable()
        old = self._active
        self._active = True
        self.Document._log(lambda: setattr(self, "_active", old))

    def Duplicate(self, name):
        doc = self.Document
        doc._check_modifiable()
        _require(isinstance(name, type("")) and name, "Duplicate takes a name")
        for sid in self.Family._symbol_ids:
            if doc.GetElement(sid).Name == name:
                raise ArgumentException("The name '%s' is already in use." % name)
        width = self.get_Parameter(BuiltInParameter.FAMILY_WIDTH_PARAM).AsDouble()
        height = self.get_Parameter(BuiltInParameter.FAMILY_HEIGHT_PARAM).AsDouble()
        new = FamilySymbol(doc, self.Family, name, width, height, active=False)
        doc._add(new)
        self.Family._symbol_ids.append(new.Id)
        doc._log(lambda: self.Family._symbol_ids.remove(new.Id))
        return new


class Wall(Element):
    category = BuiltInCategory.OST_Walls

    @staticmethod
    def Create(*args):
        _require(len(args) == 8, "this fake knows only the 8-argument Wall.Create, got %d arguments" % len(args))
        doc, curve, type_id, level_id, height, offset, flip, structural = args
        _require(isinstance(doc, Document), "Wall.Create: argument 1 must be a Document")
        _require(isinstance(curve, Curve), "Wall.Create: argument 2 must be a Curve")
        _require(isinstance(type_id, ElementId), "Wall.Create: wallTypeId must be an ElementId")
        _require(isinstance(level_id, ElementId), "Wall.Create: levelId must be an ElementId")
        _require(_is_number(height) and _is_number(offset), "Wall.Create: height and offset must be numbers")
        _require(isinstance(flip, bool) and isinstance(structural, bool), "Wall.Create: flip and structural must be bool")
        doc._check_modifiable()
        _require(isinstance(doc.GetElement(type_id), WallType), "Wall.Create: wallTypeId is not a wall type")
        _require(isinstance(doc.GetElement(level_id), Level), "Wall.Create: levelId is not a level")
        _require(height > 0, "Wall.Create: height must be positive")
        wall = Wall(doc)
        wall.Location = LocationCurve(curve)
        wall.WallType = doc.GetElement(type_id)
        wall.LevelId = level_id
        wall.Flipped = flip
        wall.Structural = structural
        wall._set_param(BuiltInParameter.WALL_USER_HEIGHT_PARAM, float(height))
        wall._set_param(BuiltInParameter.WALL_BASE_OFFSET, float(offset))
        for other in doc.elements_of(Wall):
            if _overlapping(other.Location.Curve, curve):
                doc._post(FailureMessage(BuiltInFailures.OverlapFailures.WallsOverlap, FailureSeverity.Warning,
                                         "Highlighted walls overlap."))
        doc._add(wall)
        return wall


def _overlapping(a, b):
    """Collinear segments sharing more than a point (plan, feet)."""
    a0, a1 = a.GetEndPoint(0), a.GetEndPoint(1)
    b0, b1 = b.GetEndPoint(0), b.GetEndPoint(1)
    dx, dy = a1.X - a0.X, a1.Y - a0.Y
    length = math.hypot(dx, dy)
    ux, uy = dx / length, dy / length
    for p in (b0, b1):
        if abs((p.X - a0.X) * uy - (p.Y - a0.Y) * ux) > 1e-6:
            return False
    t = sorted([(b0.X - a0.X) * ux + (b0.Y - a0.Y) * uy, (b1.X - a0.X) * ux + (b1.Y - a0.Y) * uy])
    return min(t[1], length) - max(t[0], 0.0) > 1e-6


class FamilyInstance(Element):
    pass


class _Creation(object):
    def __init__(self, doc):
        self._doc = doc

    def NewFamilyInstance(self, *args):
        _require(len(args) == 5, "this fake knows only NewFamilyInstance(XYZ, FamilySymbol, Element, Level, "
                                 "StructuralType), got %d arguments" % len(args))
        point, symbol, host, level, structural_type = args
        _require(isinstance(point, XYZ), "NewFamilyInstance: location must be an XYZ")
        _require(isinstance(symbol, FamilySymbol), "NewFamilyInstance: symbol must be a FamilySymbol")
        _require(isinstance(host, Element), "NewFamilyInstance: host must be an Element")
        _require(isinstance(level, Level), "NewFamilyInstance: level must be a Level")
        _require(structural_type in (StructuralType.NonStructural, StructuralType.Column),
                 "NewFamilyInstance: structuralType must be a StructuralType")
        self._doc._check_modifiable()
        if not symbol.IsActive:
            raise ArgumentException("The symbol is not active.")
        _require(host.Id is not None and self._doc.GetElement(host.Id) is host, "NewFamilyInstance: host is not in the document")
        instance = FamilyInstance(self._doc, symbol.Name)
        instance.Symbol = symbol
        instance.Host = host
        instance.LevelId = level.Id
        instance.Location = LocationPoint(point)
        instance._set_param(BuiltInParameter.INSTANCE_SILL_HEIGHT_PARAM, point.Z - level.Elevation)
        self._doc._add(instance)
        width = symbol.get_Parameter(BuiltInParameter.FAMILY_WIDTH_PARAM).AsDouble()
        if isinstance(host, Wall) and width > host.Location.Curve.Length:
            # Revit finds this at regeneration and offers to delete the instance.
            self._doc._post(FailureMessage(FailureDefinitionId("cannot-cut"), FailureSeverity.Error,
                                           "Can't cut instance out of wall.", [instance.Id],
                                           [FailureResolutionType.DeleteElements]))
        return instance


class Document(object):
    def __init__(self, title="fake.rvt"):
        self.Title = title
        self._elements = {}
        self._next_id = 1000
        self._transaction = None
        self._pending = []
        self.shown_warnings = []
        self.group_history = []  # (group name, final status, [(transaction name, status)])
        self.fail_regenerate = False
        self.fail_commit = False
        self.regenerate_count = 0
        self.Create = _Creation(self)

    # -- what tests and the writer read
    def GetElement(self, element_id):
        return self._elements.get(element_id.Value) if isinstance(element_id, ElementId) else None

    def elements_of(self, cls):
        return [e for _, e in sorted(self._elements.items()) if isinstance(e, cls)]

    @property
    def IsModifiable(self):
        return self._transaction is not None

    def Regenerate(self):
        self._check_modifiable()
        if self.fail_regenerate:
            raise InvalidOperationException("Regeneration failed.")
        self.regenerate_count += 1

    def Delete(self, element_id):
        self._check_modifiable()
        element = self._elements.pop(element_id.Value)
        self._log(lambda: self._elements.__setitem__(element_id.Value, element))

    # -- test set-up: elements that exist before the import (no transaction needed)
    def add_level(self, name, elevation_ft):
        return self._add(Level(self, name, elevation_ft), setup=True)

    def add_wall_type(self, name, width_ft):
        return self._add(WallType(self, name, width_ft), setup=True)

    def add_family(self, name, category, types):
        """``types``: [(name, width_ft, height_ft)]; returns (family, [symbols])."""
        family = self._add(Family(self, name, category), setup=True)
        symbols = []
        for type_name, width, height in types:
            symbol = self._add(FamilySymbol(self, family, type_name, width, height), setup=True)
            family._symbol_ids.append(symbol.Id)
            symbols.append(symbol)
        return family, symbols

    # -- internals
    def _check_modifiable(self):
        if self._transaction is None:
            raise ModificationOutsideTransactionException(
                "Modifying is forbidden because the document has no open transaction.")

    def _add(self, element, setup=False):
        if not setup:
            self._check_modifiable()
        self._next_id += 1
        element.Id = ElementId(self._next_id)
        self._elements[element.Id.Value] = element
        if not setup:
            key = element.Id.Value
            self._log(lambda: self._elements.pop(key, None))
        return element

    def _log(self, undo):
        self._transaction._undo.append(undo)

    def _post(self, failure):
        self._pending.append(failure)


class FailureHandlingOptions(object):
    def __init__(self):
        self.preprocessor = None

    def SetFailuresPreprocessor(self, preprocessor):
        _require(isinstance(preprocessor, IFailuresPreprocessor), "not an IFailuresPreprocessor")
        self.preprocessor = preprocessor
        return self


class Transaction(object):
    def __init__(self, doc, name):
        _require(isinstance(doc, Document), "Transaction takes a Document")
        self._doc = doc
        self.name = name
        self._status = TransactionStatus.Uninitialized
        self._undo = []
        self._options = FailureHandlingOptions()

    def GetFailureHandlingOptions(self):
        return self._options

    def SetFailureHandlingOptions(self, options):
        self._options = options

    def GetStatus(self):
        return self._status

    def HasStarted(self):
        return self._status != TransactionStatus.Uninitialized

    def HasEnded(self):
        return self._status in (TransactionStatus.Committed, TransactionStatus.RolledBack)

    def Start(self):
        if self._doc._transaction is not None:
            raise InvalidOperationException("Another transaction is already open in the document.")
        if self._status != TransactionStatus.Uninitialized:
            raise InvalidOperationException("The transaction has already been started.")
        self._doc._transaction = self
        self._status = TransactionStatus.Started
        group = _open_group(self._doc)
        if group is not None:
            group._transactions.append(self)
        return self._status

    def Commit(self):
        self._require_started()
        if self._doc.fail_commit:
            self._doc._post(FailureMessage(FailureDefinitionId("unresolvable"), FailureSeverity.Error,
                                           "An error Revit cannot resolve."))
        pending, self._doc._pending = self._doc._pending, []
        if pending and self._options.preprocessor is not None:
            accessor = FailuresAccessor(self._doc, pending)
            result = self._options.preprocessor.PreprocessFailures(accessor)
            _require(result in (FailureProcessingResult.Continue, FailureProcessingResult.ProceedWithCommit),
                     "unexpected FailureProcessingResult")
            pending = accessor.remaining()
        if any(f.GetSeverity() == FailureSeverity.Error for f in pending):
            # Errors left unresolved: in Revit the user gets a dialog and the transaction rolls back.
            self.RollBack()
            return self._status
        self._doc.shown_warnings.extend(f.GetDescriptionText() for f in pending)
        self._doc._transaction = None
        self._status = TransactionStatus.Committed
        return self._status

    def RollBack(self):
        self._require_started()
        for undo in reversed(self._undo):
            undo()
        self._undo = []
        self._doc._pending = []
        self._doc._transaction = None
        self._status = TransactionStatus.RolledBack
        return self._status

    def _require_started(self):
        if self._status != TransactionStatus.Started:
            raise InvalidOperationException("The transaction has not been started (status %s)." % self._status)


_GROUPS = {}


def _open_group(doc):
    return _GROUPS.get(id(doc))


class TransactionGroup(object):
    def __init__(self, doc, name):
        _require(isinstance(doc, Document), "TransactionGroup takes a Document")
        self._doc = doc
        self.name = name
        self._status = TransactionStatus.Uninitialized
        self._transactions = []

    def GetStatus(self):
        return self._status

    def Start(self):
        if self._status != TransactionStatus.Uninitialized:
            raise InvalidOperationException("The group has already been started.")
        if _open_group(self._doc) is not None:
            raise InvalidOperationException("this fake does not nest transaction groups")
        _GROUPS[id(self._doc)] = self
        self._status = TransactionStatus.Started
        return self._status

    def _end(self, status):
        if self._status != TransactionStatus.Started:
            raise InvalidOperationException("The group has not been started.")
        if self._doc._transaction is not None:
            raise InvalidOperationException("A transaction inside the group is still open.")
        del _GROUPS[id(self._doc)]
        self._status = status
        self._doc.group_history.append((self.name, status, [(t.name, t.GetStatus()) for t in self._transactions]))
        return status

    def Assimilate(self):
        return self._end(TransactionStatus.Committed)

    def Commit(self):
        return self._end(TransactionStatus.Committed)

    def RollBack(self):
        if self._doc._transaction is not None and self._doc._transaction in self._transactions:
            self._doc._transaction.RollBack()
        for transaction in reversed(self._transactions):
            for undo in reversed(transaction._undo):
                undo()
            transaction._undo = []
        return self._end(TransactionStatus.RolledBack)


class FilteredElementCollector(object):
    def __init__(self, doc):
        self._items = [e for _, e in sorted(doc._elements.items())]

    def OfClass(self, cls):
        self._items = [e for e in self._items if isinstance(e, cls)]
        return self

    def OfCategory(self, category):
        self._items = [e for e in self._items if e.category == category]
        return self

    def WhereElementIsElementType(self):
        self._items = [e for e in self._items if isinstance(e, ElementType)]
        return self

    def ToElements(self):
        return list(self._items)

    def __iter__(self):
        return iter(list(self._items))


# -- failure handling
class FailureSeverity(object):
    Warning = "Warning"
    Error = "Error"


class FailureProcessingResult(object):
    Continue = "Continue"
    ProceedWithCommit = "ProceedWithCommit"
    ProceedWithRollBack = "ProceedWithRollBack"


class Guid(object):
    def __init__(self, text):
        self._text = text

    def __eq__(self, other):
        return isinstance(other, Guid) and other._text == self._text

    def __ne__(self, other):
        return not self == other

    def __hash__(self):
        return hash(self._text)


class FailureDefinitionId(object):
    def __init__(self, guid):
        self.Guid = Guid(guid)


class BuiltInFailures(object):
    class OverlapFailures(object):
        WallsOverlap = FailureDefinitionId("f657364a-e0b7-46aa-8c17-edd8e59683b9")
        DuplicateInstances = FailureDefinitionId("df71228b-7a2c-4d8b-8e32-6a8bbc9f0a3c")


class FailureResolutionType(object):
    DeleteElements = "DeleteElements"
    Default = "Default"


class FailureMessage(object):
    def __init__(self, definition_id, severity, text, failing_ids=(), resolutions=()):
        self._definition_id = definition_id
        self._severity = severity
        self._text = text
        self._failing_ids = list(failing_ids)
        self._resolutions = list(resolutions)
        self._current = None

    def GetFailingElementIds(self):
        return list(self._failing_ids)

    def HasResolutionOfType(self, resolution_type):
        return resolution_type in self._resolutions

    def SetCurrentResolutionType(self, resolution_type):
        _require(resolution_type in self._resolutions, "the failure has no such resolution")
        self._current = resolution_type

    def GetFailureDefinitionId(self):
        return self._definition_id

    def GetSeverity(self):
        return self._severity

    def GetDescriptionText(self):
        return self._text


class FailuresAccessor(object):
    def __init__(self, doc, messages):
        self._doc = doc
        self._messages = list(messages)

    def GetFailureMessages(self):
        return list(self._messages)

    def DeleteWarning(self, message):
        _require(message.GetSeverity() == FailureSeverity.Warning, "DeleteWarning: not a warning")
        self._messages.remove(message)

    def ResolveFailure(self, message):
        _require(message._current is not None, "ResolveFailure: no current resolution type set")
        if message._current == FailureResolutionType.DeleteElements:
            for element_id in message._failing_ids:
                if self._doc.GetElement(element_id) is not None:
                    self._doc.Delete(element_id)
        self._messages.remove(message)

    def remaining(self):
        return list(self._messages)


class IFailuresPreprocessor(object):
    """Interface: subclasses implement ``PreprocessFailures(failuresAccessor)``."""

    def PreprocessFailures(self, failures_accessor):
        raise NotImplementedError
