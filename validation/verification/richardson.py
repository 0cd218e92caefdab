"""Richardson extrapolation and the GCI of one output on mesh levels, from a shell.

The method lives in the package, :mod:`pfem_skfem.verify.richardson` (Celik et al. 2008; the
least-squares fit of Eça & Hoekstra 2014); this script is its command line::

    python validation/verification/richardson.py 0.002:181.1 0.004:181.9 0.008:183.4
    python validation/verification/richardson.py H:VALUE ... --least-squares --json

Each argument is one level, ``h:value`` (h in any length unit: only ratios enter; the value in
any unit). Exit code 2 on bad input, with the reason on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys

from pfem_skfem.verify.richardson import least_squares, richardson


def _cli(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Richardson extrapolation / GCI of one output on mesh "
                                             "levels (Celik et al. 2008).")
    ap.add_argument("levels", nargs="+", help="h:value pairs, e.g. 0.002:181.1 0.004:181.9 0.008:183.4")
    ap.add_argument("--noise", type=float, default=0.0, help="scatter of the values not due to the mesh")
    ap.add_argument("--least-squares", action="store_true", help="fit all levels (4 or more)")
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args(argv)
    try:
        pairs = [tuple(float(v) for v in s.split(":")) for s in args.levels]
        h, values = zip(*pairs)
        fn = least_squares if args.least_squares else richardson
        res = fn(h, values, noise=args.noise)
    except ValueError as err:
        print(f"richardson: error: {err}", file=sys.stderr)
        return 2
    print(json.dumps(res.to_dict(), indent=1) if args.json else res.describe())
    return 0


if __name__ == "__main__":
    sys.exit(_cli())
