# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Print the forecaster's parameter contract as a Markdown table (docs/node.md holds it).

Usage: ``.venv/bin/python scripts/contract_table.py``; ``test/test_docs.py`` checks that
docs/node.md carries the table of the current ``ship_dmd_forecast/config.py``.
"""
import sys

from ship_dmd_forecast.config import PARAMETERS


def _cell(text):
    return str(text).replace('|', '\\|')


def contract_table(parameters=PARAMETERS):
    """Return the Markdown lines of one table row per parameter of ``parameters``."""
    lines = ['| parameter | type | default | unit | allowed | change at run time | meaning |',
             '|---|---|---|---|---|---|---|']
    for p in parameters:
        default = list(p.default) if p.value_type is tuple else p.default
        change = 'read-only' if p.read_only else f"rebuilds {p.restarts or 'nothing'}"
        kind = 'list of str' if p.value_type is tuple else p.value_type.__name__
        lines.append(f'| `{p.name}` | {kind} | `{default!r}` | {_cell(p.unit) or "-"} | '
                     f'{_cell(p.constraints) or "-"} | {change} | {_cell(p.description)} |')
    return lines


if __name__ == '__main__':
    sys.stdout.write('\n'.join(contract_table()) + '\n')
