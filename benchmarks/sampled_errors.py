#!/usr/bin/env python3
"""The error table of doc/sampled_motions.md: inputs from sampled motions against the closed
form, over sample spacing x step x method, for the motions of the test suite.

    .venv/bin/python benchmarks/sampled_errors.py [--write]

Each entry is max |u - u_exact| / peak |u_exact| over the whole solve, first row included,
the largest over the inputs; the row 'analytic' is the same motion given as a function (the
method's own error). --write replaces the table in doc/sampled_motions.md.
"""
from __future__ import annotations

import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, 'test'))

from sampled_support import CASES, errors  # noqa: E402  (the cases the tests check)

SPACINGS = (None, 0.5e-3, 1e-3, 2e-3, 10e-3, 20e-3)
DTS = (0.5e-3, 1e-3, 10e-3)
METHODS = ('euler', 'bdf2', 'bdf4')
DOC = os.path.join(ROOT, 'doc', 'sampled_motions.md')
BEGIN, END = '<!-- table: benchmarks/sampled_errors.py -->', '<!-- end of table -->'


def table() -> str:
    head = '| samples | ' + ' | '.join(f'{m} {dt * 1e3:g} ms' for m in METHODS for dt in DTS)
    rule = '|---|' + '---|' * (len(METHODS) * len(DTS))
    out = []
    for name in CASES:
        out += [f'**{name}**', '', head + ' |', rule]
        for spacing in SPACINGS:
            label = 'analytic' if spacing is None else f'{spacing * 1e3:g} ms'
            cells = [f'{errors(name, spacing, dt, m)[0]:.1e}' for m in METHODS for dt in DTS]
            out.append(f'| {label} | ' + ' | '.join(cells) + ' |')
        out.append('')
    return '\n'.join(out)


def main(argv: list[str]) -> int:
    text = table()
    if '--write' in argv:
        doc = open(DOC).read()
        new = re.sub(re.escape(BEGIN) + '.*?' + re.escape(END),
                     lambda _: f'{BEGIN}\n{text}\n{END}', doc, flags=re.S)
        open(DOC, 'w').write(new)
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
