"""``ul-inverse plot BAG``: the plot of a recorded bag (``app.bagplot``)."""
from __future__ import annotations

import argparse
import sys
from typing import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='ul-inverse plot', description='plot a recorded bag')
    parser.add_argument('bag')
    parser.add_argument('-o', '--out')
    args = parser.parse_args(argv)
    from .bagplot import plot_bag
    out = plot_bag(args.bag, args.out)
    print(out)
    return 0
