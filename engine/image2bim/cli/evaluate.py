"""``image2bim evaluate PRED GT``: the paper's metrics of a bim.json against the true one.

Prints a table of windows and doors found / missed / false, perimeter and footprint area with
precision, recall, F1 and IoU, opening centre and size errors and wall height errors (see
``image2bim.evaluate``). ``--json`` prints every number instead. ``--targets interior|exterior``
adds the issue's pass marks that the result misses. Exit 0 when it ran (whatever the scores),
2 when a file cannot be read or is not bim.json.
"""

from __future__ import annotations

import json


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "evaluate", help="compare a bim.json with the true one (the paper's metrics)",
        description="Fit the prediction onto the truth (rotation about z and a shift, no scale), then "
                    "report windows and doors found, perimeter accuracy and footprint IoU.")
    p.add_argument("pred", metavar="PRED", help="predicted bim.json")
    p.add_argument("gt", metavar="GT", help="true bim.json")
    p.add_argument("--json", action="store_true", help="print the full result as JSON")
    p.add_argument("--targets", choices=["interior", "exterior"],
                   help="also list the issue's targets this result misses")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..evaluate import check_targets, evaluate_files, format_table

    result = evaluate_files(args.pred, args.gt)
    failed = check_targets(result, args.targets) if args.targets else None
    if args.json:
        out = result.to_dict()
        if failed is not None:
            out["failed_targets"] = failed
        print(json.dumps(out, indent=2))
        return 0
    print(f"{args.pred} against {args.gt}")
    print(format_table(result))
    if failed is not None:
        print(f"Targets ({args.targets}): " + ("all met" if not failed else f"{len(failed)} missed"))
        for line in failed:
            print(f"  - {line}")
    return 0
