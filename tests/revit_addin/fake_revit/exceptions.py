# -*- coding: utf-8 -*-
"""Fake ``Autodesk.Revit.Exceptions``: the exception types the real API raises."""
from __future__ import division, print_function, unicode_literals


class ApplicationException(Exception):
    pass


class ArgumentException(ApplicationException):
    pass


class ArgumentsInconsistentException(ArgumentException):
    pass


class InvalidOperationException(ApplicationException):
    pass


class ModificationOutsideTransactionException(InvalidOperationException):
    pass
