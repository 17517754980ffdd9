#!/usr/bin/env python3
# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Print the README's headline table from study outputs (``summary.json`` of ``evaluate``).

Usage::

    .venv/bin/python scripts/headline.py results/study_*/summary.json

One row per bag and NOW, held out: median NRMSE of ``auto``, of the best baseline (chosen on
even windows), of the best fixed ADMD setup and of the paper's setup, with auto's relative
skill and two-sided paired Wilcoxon p-values, and the empirical coverage and mean width (in
whole-series deviations) of auto's 90 % interval.
"""
import json
import sys

NAMES = {'var': 'VAR', 'channel_ar': 'channel AR', 'periodic_persistence': 'periodic persistence',
         'window_mean': 'window mean', 'hankel': 'Hankel DMD', 'persistence': 'persistence'}


def _setup(entry):
    return f"({entry['niw']},{entry['nde']},{entry['nts']})"


def _skill(auto, other):
    return 100.0 * (other - auto) / other


def rows(summary):
    """Yield the table rows of one study's summary."""
    for label, bag in summary['bags'].items():
        for cell in bag['skill_held_out']:
            methods, tests = cell['methods'], cell['paired_tests']
            auto = methods['auto']['nrmse']['median']
            base_key = cell['best_baseline']['method']
            base = methods.get('best_baseline', methods.get(base_key))
            best, paper = methods['best_admd'], methods['paper_setup']
            interval = cell['auto_interval']
            yield (f"| {label} | {cell['now']} | **{auto:.3f}** "
                   f"| {NAMES.get(base_key, base_key)} {base['nrmse']['median']:.3f} "
                   f"({_skill(auto, base['nrmse']['median']):+.1f} %, "
                   f"p {tests['auto~best_baseline']['wilcoxon_p_two_sided']:.1g}) "
                   f"| {_setup(best)} {best['nrmse']['median']:.3f} "
                   f"({_skill(auto, best['nrmse']['median']):+.1f} %) "
                   f"| {_setup(paper)} {paper['nrmse']['median']:.3f} "
                   f"({_skill(auto, paper['nrmse']['median']):+.1f} %) "
                   f"| {methods['persistence']['nrmse']['median']:.3f} "
                   f"| {interval['coverage']:.3f} | {interval['width']:.2f} |")


def main(argv=None):
    """Print the table for every summary given; return the exit code."""
    paths = sys.argv[1:] if argv is None else argv
    if not paths:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    print('| bag | NOW | auto | best baseline (auto vs it, p) | best fixed ADMD (auto vs it) '
          '| paper setup (auto vs it) | persistence | 90 % coverage | width |')
    print('|---|---|---|---|---|---|---|---|---|')
    for path in paths:
        with open(path, encoding='utf-8') as stream:
            for row in rows(json.load(stream)):
                print(row)
    return 0


if __name__ == '__main__':
    sys.exit(main())
