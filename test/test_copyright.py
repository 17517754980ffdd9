# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Every source file carries the project's copyright and SPDX licence header.

ament_copyright is not available as a wheel, so this check is our own.
"""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEADER = ('# Copyright 2026 ship_dmd_forecast contributors\n'
          '# SPDX-License-Identifier: Apache-2.0\n')
SOURCE_DIRS = ('ship_dmd_forecast', 'test', 'bench', 'examples', 'scripts', '.ci')


def _sources():
    files = [ROOT / 'setup.py']
    for directory in SOURCE_DIRS:
        for path in sorted((ROOT / directory).rglob('*')):
            if path.suffix in ('.py', '.sh') or path.name == 'run':
                files.append(path)
    return files


def test_sources_found():
    assert len(_sources()) > 10


@pytest.mark.linter
@pytest.mark.parametrize('path', _sources(), ids=lambda p: str(p.relative_to(ROOT)))
def test_copyright_header(path):
    text = path.read_text(encoding='utf-8')
    if text.startswith('#!'):
        text = text.split('\n', 1)[1]
    assert text.startswith(HEADER), f'{path} lacks the copyright/SPDX header'
