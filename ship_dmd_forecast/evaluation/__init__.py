# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Offline statistical study of ADMD forecasting on recorded bags.

The package's face: the study's public names, gathered from the modules that define them
(:mod:`.design`, :mod:`.methods`, :mod:`.tasks`, :mod:`.executors`, :mod:`.modal`,
:mod:`.results`, :mod:`.study`, :mod:`.summary`, :mod:`.table`); figures (:mod:`.figures`) and the
``evaluate`` command (:mod:`.cli`) are imported on their own.
"""
from .design import (  # noqa: F401
    ALL_METHODS, DEFAULT_HANKEL_SHIFTS, DEFAULT_HISTORY_WAVES, DEFAULT_NDE, DEFAULT_NIW,
    DEFAULT_NOW, DEFAULT_NTS, DEFAULT_SAMPLES, draw_origins, max_cross_correlation, METRICS,
    Series, standardisation, StudyDesign, window_indices)
from .executors import run_tasks, single_blas_thread  # noqa: F401
from .methods import (  # noqa: F401
    FITTED, forecast_method, history_waves, INTERVAL_LEVEL, interval_statistics, lag_history,
    window_length)
from .modal import modal_analysis, ModalResult  # noqa: F401
from .results import (  # noqa: F401
    AUTO, BagResult, BASELINES, CHANNEL_AR, DMD, HANKEL, INTERVAL_STATISTICS, PERIODIC,
    PERSISTENCE, StudyResult, VAR, WINDOW_MEAN, window_scores)
from .study import run_study  # noqa: F401
from .summary import (  # noqa: F401
    headline, interval_summary, metric_consistency, modal_summary, paired_test, skill,
    summarize, summarize_bag)
from .table import table_columns, table_rows, write_table  # noqa: F401
from .tasks import (  # noqa: F401
    CHUNK_WINDOWS, evaluate_chunk, fit_key, persistence_scores, plan_method_tasks, plan_tasks,
    Task)
