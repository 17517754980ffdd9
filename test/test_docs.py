# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""The documents say what the code does: the contract table is current, every link resolves."""
import pathlib
import re
import runpy

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / 'README.md', *sorted((ROOT / 'docs').rglob('*.md'))]
LINK = re.compile(r'\]\(([^)#\s]+)(?:#[^)]*)?\)')


def test_node_md_carries_the_current_parameter_contract():
    """docs/node.md holds the table scripts/contract_table.py prints from config.py."""
    table = runpy.run_path(str(ROOT / 'scripts' / 'contract_table.py'))['contract_table']()
    text = (ROOT / 'docs' / 'node.md').read_text()
    assert '\n'.join(table) in text, \
        'docs/node.md: regenerate the table with .venv/bin/python scripts/contract_table.py'


def test_relative_links_of_the_documents_resolve():
    """Every relative Markdown link of README.md and docs/ names an existing file."""
    broken = []
    for document in DOCUMENTS:
        for target in LINK.findall(document.read_text()):
            if '://' not in target and not (document.parent / target).exists():
                broken.append(f'{document.relative_to(ROOT)} -> {target}')
    assert broken == []
