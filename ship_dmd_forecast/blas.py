# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Thread limits of the BLAS/LAPACK libraries that numpy and scipy load (node and study)."""
import os


def limit_blas_threads(threads):
    """
    Limit the BLAS thread pools of this process to ``threads`` threads.

    The fits multiply matrices of at most a few hundred rows, where one BLAS thread is
    faster than several; a multithreaded OpenBLAS on a loaded two-core machine made single
    fits up to 70 times slower than with one thread. Environment variables
    (``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``) set by the user take precedence.

    Parameters
    ----------
    threads : int
        Threads per BLAS pool; 0 leaves the libraries' defaults.

    Returns
    -------
    str
        How the limit was applied.

    """
    if threads <= 0:
        return 'library default'
    if any(v in os.environ for v in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS')):
        return 'environment'
    import scipy.linalg  # noqa: F401  (load scipy's own BLAS before limiting it)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        pass
    else:
        threadpool_limits(limits=threads, user_api='blas')
        return 'threadpoolctl'
    import ctypes
    import re
    with open('/proc/self/maps', encoding='utf-8') as maps:
        libraries = sorted(set(re.findall(r'(/\S*openblas\S*\.so\S*)', maps.read())))
    applied = []
    for path in libraries:
        library = ctypes.CDLL(path)
        for symbol in ('scipy_openblas_set_num_threads64_', 'scipy_openblas_set_num_threads',
                       'openblas_set_num_threads64_', 'openblas_set_num_threads'):
            if hasattr(library, symbol):
                getattr(library, symbol)(int(threads))
                applied.append(path)
                break
    return f'openblas ({len(applied)} libraries)' if applied else 'not applied'
