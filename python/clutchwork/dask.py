"""Sweeps distributed over a ``dask.distributed`` cluster.

The model is shipped once to every worker (``Client.scatter(..., broadcast=True)``: it
pickles as its text and rebuilds there), the designs are cut into batches, each batch is
one task that runs its rows on the worker with the GIL released, and the results are
gathered in order into the DataFrame :meth:`clutchwork.SweepResult.to_pandas` gives for
the same sweep run locally, value for value.

A model's included files are read from the same paths on the workers (a shared file
system, or a cluster on one machine).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, List, Optional, Sequence, Tuple

import numpy as np

from . import _native
from ._api import ModelLike, _system, aligned, checked, design_matrix
from ._result import SweepResult

if TYPE_CHECKING:
    import pandas
    from distributed import Client


def _run_batch(
    system: _native.System,
    paths: List[str],
    rows: np.ndarray,
    metrics: List[str],
    options: dict,
) -> Tuple[List[str], np.ndarray, List[Optional[str]]]:
    """One task: the rows of a batch, one after another on the worker's thread."""
    return system.sweep(paths, aligned(rows), metrics, options, 1)


def sweep(
    client: "Client",
    model: ModelLike,
    designs: Any,
    metrics: Optional[Sequence[str]] = None,
    *,
    batch_size: Optional[int] = None,
    **options: Any,
) -> "pandas.DataFrame":
    """Runs ``model`` once per row of ``designs`` on the cluster of ``client`` and
    returns one row per run: the parameters, the ``metrics`` and ``error`` (``None``, or
    why the run failed), as :func:`clutchwork.sweep` does locally.

    ``designs`` is a DataFrame or a mapping of equal-length columns named by parameter
    (:func:`clutchwork.grid` makes one from a grid). ``batch_size`` is the number of runs
    per task (by default, four tasks per worker thread). ``options`` are those of
    :func:`clutchwork.simulate`. The metrics, parameters and options are checked here
    before anything is sent.
    """
    system = _system(model)
    paths, matrix = design_matrix(designs)
    metrics = list(metrics or [])
    # A sweep of no runs checks the metrics, parameter names and options locally.
    empty = _run_batch(system, paths, matrix[:0], metrics, options)
    n = len(matrix)
    if batch_size is None:
        threads = sum(client.nthreads().values()) or 1
        batch_size = max(1, math.ceil(n / (4 * threads)))
    if batch_size < 1:
        raise ValueError(f"batch_size must be at least 1, not {batch_size}")
    shared = client.scatter(system, broadcast=True, hash=False)
    futures = [
        client.submit(
            _run_batch, shared, paths, matrix[k : k + batch_size], metrics, options, pure=False
        )
        for k in range(0, n, batch_size)
    ]
    parts = client.gather(futures) if futures else [empty]
    return checked(system, SweepResult._from_native(paths, matrix, parts)).to_pandas()
