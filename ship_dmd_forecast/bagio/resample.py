# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
A bag read onto the uniform DMD grid exactly as the forecaster node grids its inputs.

The one adapter from bag I/O to the grid: :func:`resample_bag` reads a bag
(:func:`ship_dmd_forecast.bagio.reader.read_bag`), takes the encounter period from the run
metadata (:mod:`ship_dmd_forecast.bagio.metadata`) or estimates it like the node, and pushes
the messages through :class:`ship_dmd_forecast.grid.GridResampler`.
"""
from ship_dmd_forecast.bagio.metadata import encounter_period
from ship_dmd_forecast.bagio.reader import read_bag
from ship_dmd_forecast.config import max_gap_s as max_gap_s_of
from ship_dmd_forecast.config import SAMPLES_PER_WAVE, TE_VARIABLE
from ship_dmd_forecast.encounter import estimate_encounter_period
from ship_dmd_forecast.grid import resample_topics
from ship_dmd_forecast.variables import KindExtractor, resolve


def resample_bag(bag_path, variables, samples_per_wave=SAMPLES_PER_WAVE, encounter_period_s=None,
                 max_gap_s=None, te_variable=TE_VARIABLE, topic_names=None, sampling='mean'):
    """
    Read a bag and resample it onto the DMD grid exactly as the forecaster node does.

    Parameters
    ----------
    bag_path : str or path-like
        rosbag2 directory (MCAP storage).
    variables : sequence of str
        State variables (registry names), in column order.
    samples_per_wave : int
        Grid steps per encounter wave (the paper uses 32).
    encounter_period_s : float, optional
        Encounter period [s]. ``None`` or 0: the bag's run metadata value
        (``mean_encounter_period_s`` or ``encounter_period_s``, at the top level or under
        ``run`` or ``simulation``) if present, else the median up-crossing period of
        ``te_variable`` over the whole record (:func:`estimate_encounter_period`).
    max_gap_s : float, optional
        Longest accepted interval between two messages of a topic [s]; default
        :data:`ship_dmd_forecast.config.MAX_GAP_STEPS` grid steps.
    te_variable : str
        Variable used when the encounter period has to be estimated.
    topic_names : dict, optional
        ``kind -> topic`` when the bag does not use the default names of
        :data:`ship_dmd_forecast.messages.TOPICS`.
    sampling : {'mean', 'interpolate'}
        How a grid row is made (:class:`ship_dmd_forecast.grid.GridResampler`; the
        node's ``grid_sampling``).

    Returns
    -------
    GridSeries

    """
    needed = [resolve([v])[0].kind for v in variables]
    if not encounter_period_s:      # None or 0, as the node's encounter_period parameter
        encounter_period_s = None
    if encounter_period_s is None:
        needed.append(resolve([te_variable])[0].kind)
    bag = read_bag(bag_path, required=tuple(dict.fromkeys(needed)), topics=topic_names)
    topics = {kind: (data.stamps_ns, data.values) for kind, data in bag.topics.items()}
    if encounter_period_s is None:
        encounter_period_s = encounter_period(bag.metadata)
    if encounter_period_s is None:
        te_var = resolve([te_variable])[0]
        if te_var.kind not in topics:
            raise ValueError(f'no {te_var.kind} messages to estimate the encounter period')
        stamps, fields = topics[te_var.kind]
        values = KindExtractor(te_var.kind, [te_var])(fields)[:, 0]
        encounter_period_s = estimate_encounter_period(stamps, values)
    if not (encounter_period_s > 0.0 and samples_per_wave >= 1):
        raise ValueError('need encounter_period_s > 0 and samples_per_wave >= 1')
    dt = encounter_period_s / samples_per_wave
    series = resample_topics(topics, variables, dt,
                             max_gap_s_of({'max_gap_s': max_gap_s}, dt), sampling=sampling)
    series.encounter_period = float(encounter_period_s)
    return series
