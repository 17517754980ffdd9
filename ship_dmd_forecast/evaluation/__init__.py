# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""
Offline statistical study of ADMD forecasting on recorded bags.

The package's face: the study's public names, gathered from the modules that define them
(:mod:`.design`, :mod:`.tasks`, :mod:`.executors`, :mod:`.modal`, :mod:`.results`,
:mod:`.study`, :mod:`.summary`, :mod:`.table`); figures (:mod:`.figures`) and the
``evaluate`` command (:mod:`.cli`) are imported on their own.
"""
from .design import (  # noqa: F401
    DEFAULT_HANKEL_SHIFTS, DEFAULT_NDE, DEFAULT_NIW, DEFAULT_NOW, DEFAULT_NTS, DEFAULT_SAMPLES,
    draw_origins, max_cross_correlation, METRICS, Series, standardisation, StudyDesign,
    window_indices)
from .executors import run_tasks, single_blas_thread  # noqa: F401
from .modal import modal_analysis, ModalResult  # noqa: F401
from .results import (  # noqa: F401
    BagResult, DMD, HANKEL, PERSISTENCE, StudyResult, window_scores)
from .study import Progress, run_study  # noqa: F401
from .summary import (  # noqa: F401
    headline, metric_consistency, modal_summary, summarize, summarize_bag)
from .table import table_columns, write_table  # noqa: F401
from .tasks import (  # noqa: F401
    CHUNK_WINDOWS, evaluate_chunk, fit_key, persistence_scores, plan_tasks, Task)
