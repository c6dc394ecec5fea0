# -*- coding: utf-8 -*-
"""Print the Revit import plan of a bim.json without Revit: ``python revit_addin/dry_run.py BIM_JSON``.

Runs unchanged under Python 2.7 (IronPython's language level) and Python 3 and prints the same
bytes under both: JSON with sorted keys and floats rounded to 6 decimals. The plan lists the walls
to create (feet, on the location line), the duplicates removed and why, the doors and windows with
host wall and insertion point, and everything skipped and why (see ``image2bim_revit.plan``).

Exit codes: 0 plan printed; 2 the file is unreadable or invalid (the message, naming the file and
listing each error, goes to stderr), or the command line is wrong (argparse's usage message).

Options: ``--wall-thickness M`` (the Revit wall type's, default 0.2), ``--level-elevation M``,
``--door-type NAME=WxH`` and ``--window-type NAME=WxH`` (loaded types, metres, repeatable; without
them every opening gets a new type of its measured size), ``--keep longer|confidence``.
"""
from __future__ import division, print_function, unicode_literals

import argparse
import json
import os
import sys

LIB = os.path.join(os.path.dirname(os.path.abspath(__file__)), "image2bim.extension", "lib")


def _family_type(text):
    """``NAME=WIDTHxHEIGHT`` (metres) -> a family type dict, for trying type choice without Revit."""
    name, sep, size = text.rpartition("=")
    try:
        width, height = [float(v) for v in size.lower().split("x")]
    except ValueError:
        width = height = 0.0
    if not sep or not name or not width > 0 or not height > 0:
        raise argparse.ArgumentTypeError("expected NAME=WIDTHxHEIGHT in metres, e.g. 'Single 0915'=0.915x2.134, got %r" % text)
    return {"name": name, "width": width, "height": height}


def _write(stream, text):
    """Write text to a standard stream; Python 2's wants bytes (a non-ASCII file name stays readable)."""
    if sys.version_info[0] == 2:
        text = text.encode("utf-8")
    stream.write(text)


def main(argv=None):
    if LIB not in sys.path:
        sys.path.insert(0, LIB)
    from image2bim_revit import plan, validation
    from image2bim_revit.config import PlanOptions

    parser = argparse.ArgumentParser(prog="dry_run.py", description="Print the Revit import plan of a bim.json as JSON.")
    parser.add_argument("bim_json", help="the bim.json file (metres, z up)")
    parser.add_argument("--wall-thickness", type=float, default=0.2, metavar="M",
                        help="thickness of the Revit wall type, metres (default 0.2)")
    parser.add_argument("--level-elevation", type=float, default=0.0, metavar="M",
                        help="elevation of the Revit level, metres (default 0)")
    parser.add_argument("--door-type", action="append", type=_family_type, default=[], metavar="NAME=WxH",
                        help="a loaded door type and its size in metres (repeatable)")
    parser.add_argument("--window-type", action="append", type=_family_type, default=[], metavar="NAME=WxH",
                        help="a loaded window type and its size in metres (repeatable)")
    parser.add_argument("--keep", choices=["longer", "confidence"], default="longer",
                        help="which duplicate wall survives (default: longer, confidence breaks ties)")
    args = parser.parse_args(argv)
    if not args.wall_thickness >= 0:
        parser.error("--wall-thickness must be >= 0")

    try:
        doc = validation.load_bim(args.bim_json)
    except validation.BimFileError as exc:
        _write(sys.stderr, "dry_run: %s\n" % (exc,))
        return 2
    options = PlanOptions(wall_thickness_m=args.wall_thickness, level_elevation_m=args.level_elevation,
                          door_types=args.door_type, window_types=args.window_type, keep=args.keep)
    result = plan.rounded(plan.build_plan(doc, options))
    # Explicit separators: Python 2's default with indent leaves a trailing space on each line.
    _write(sys.stdout, json.dumps(result, sort_keys=True, indent=2, separators=(",", ": ")) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
