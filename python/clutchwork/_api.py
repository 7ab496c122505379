"""Loading, simulating and sweeping models."""

from __future__ import annotations

import json
import os
import warnings
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._errors import SimulationError
from ._model import Model
from ._result import SimResult, SweepResult

System = _native.System

#: What :func:`simulate` and :func:`sweep` accept as a model.
ModelLike = Union[System, Model]


class ModelWarning(UserWarning):
    """Something a model file gives that the model does not use (an included file's own
    ``[simulation]``)."""


class SimulationWarning(UserWarning):
    """A run completed, but not as its options asked: a signal faster than its output
    interval resolves, or a method that failed and was repeated with another (the message
    says which and how to make it the file's own)."""


def _toml(value: Any) -> str:
    """A Python value as the TOML of a ``--set`` value."""
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)  # nan, inf and -inf are TOML too
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return (
            "{ " + ", ".join(f"{json.dumps(str(k))} = {_toml(v)}" for k, v in value.items()) + " }"
        )
    raise TypeError(f"cannot set a key to {value!r} ({type(value).__name__})")


def _set_arguments(set: Optional[Mapping[str, Any]]) -> list:
    return [f"{path}={_toml(value)}" for path, value in (set or {}).items()]


def _warned(system: System) -> System:
    for w in system.warnings:
        warnings.warn(w, ModelWarning, stacklevel=3)
    return system


def load(path: Union[str, os.PathLike], set: Optional[Mapping[str, Any]] = None) -> System:
    """Reads, builds and checks a model file (TOML, or JSON by the extension ``.json``).

    ``set`` changes a component's key (``{"clutch.capacity": "150 N.m"}``) or a parameter
    of the built model (``{"motor.ra.R": 0.06}``), as the command line's ``--set`` does.
    Raises :class:`ModelError` naming the file, line and column at fault.
    """
    return _warned(_native.load(os.fspath(path), _set_arguments(set)))


def loads(text: str, format: str = "toml", set: Optional[Mapping[str, Any]] = None) -> System:
    """Reads, builds and checks a model given as text, in ``format`` ``"toml"`` or
    ``"json"``; includes are found relative to the working directory. Messages name the
    text ``<string>``."""
    if format not in ("toml", "json"):
        raise ValueError(f"format must be 'toml' or 'json', not {format!r}")
    path = "<string>.json" if format == "json" else "<string>"
    return _warned(_native.loads(text, path, _set_arguments(set)))


#: How many models this process has built again from a pickle. On a Dask worker it grows
#: by one per distributed sweep: the model is shipped once per worker, not once per task.
rebuilt = 0


def _rebuild(path: str, text: str, set: list, cache_budget: Optional[int] = None) -> System:
    """Unpickles a model (``System.__reduce__``): builds it again from its text, with the
    cache budget it had."""
    global rebuilt
    rebuilt += 1
    system = _native.loads(text, path, set)
    if cache_budget is not None:
        system.set_cache_budget(cache_budget)
    return system


def list_types() -> Dict[str, str]:
    """Every component type a model can use, by name, with its description as
    ``clutchwork list`` prints it (connectors, keys with defaults and units, other
    parameters, variables)."""
    return _native.list_types()


def _system(model: ModelLike) -> System:
    if isinstance(model, Model):
        return model.build()
    if isinstance(model, System):
        return model
    raise TypeError(
        f"expected a model from clutchwork.load, loads or Model, not {type(model).__name__}"
    )


def simulate(
    model: ModelLike, params: Optional[Mapping[str, float]] = None, **options: Any
) -> SimResult:
    """Runs a model and returns its result.

    ``params`` changes parameters of the built model for this run (``{"motor.J": 0.6}``,
    SI values: ``model.parameters`` lists them). ``options`` change the model's
    ``[simulation]`` settings for this run, in SI: ``start``, ``stop``, ``rtol``, ``atol``,
    ``solver`` (``"bdf"``, ``"esdirk34"``, ``"tr_bdf2"``), one of ``interval``, ``times``
    and ``events_only``, ``max_step``, ``record`` (variable names; every variable if
    empty). The run releases the GIL. A failed run raises :class:`SimulationError` with
    the command line's message; what the command line warns of, :class:`SimulationWarning`
    warns (and ``result.warnings`` keeps).
    """
    system = _system(model)
    result = SimResult._from_native(system.simulate(options, dict(params or {})))
    for w in result.warnings:
        warnings.warn(w, SimulationWarning, stacklevel=2)
    return result


def grid(vary: Mapping[str, Sequence[float]]) -> Dict[str, np.ndarray]:
    """Every combination of the values of each parameter, as design columns (the first
    parameter varying slowest)."""
    axes = [np.asarray(v, dtype=np.float64).ravel() for v in vary.values()]
    mesh = np.meshgrid(*axes, indexing="ij") if axes else []
    return {p: m.ravel() for p, m in zip(vary, mesh)}


def design_matrix(designs: Any) -> Tuple[list, np.ndarray]:
    """The parameter paths and a runs × parameters float64 array of a design given as a
    pandas or polars DataFrame, or a mapping of equal-length columns."""
    paths = [str(c) for c in (designs.columns if hasattr(designs, "columns") else designs)]
    columns = [np.asarray(designs[p], dtype=np.float64).ravel() for p in paths]
    lengths = {len(c) for c in columns}
    if len(lengths) > 1:
        sizes = ", ".join(f"{p}: {len(c)}" for p, c in zip(paths, columns))
        raise ValueError(f"the design's columns differ in length ({sizes})")
    n = lengths.pop() if lengths else 0
    matrix = np.column_stack(columns) if columns else np.empty((n, 0))
    return paths, aligned(matrix)


def aligned(matrix: np.ndarray) -> np.ndarray:
    """``matrix`` as the native sweep reads it: C-contiguous, aligned float64 (arrays a
    Dask worker receives may be unaligned views of a message)."""
    return np.require(matrix, dtype=np.float64, requirements=["C", "A"])


def checked(system: System, result: SweepResult) -> SweepResult:
    """``result``, unless every run failed (then the command line's error, raised)."""
    if len(result) and result.failed == len(result):
        raise SimulationError(
            f"{system.path}: every run of the sweep failed; the first: {result.errors[0]}"
        )
    return result


def sweep(
    model: ModelLike,
    vary: Optional[Mapping[str, Sequence[float]]] = None,
    metrics: Optional[Sequence[str]] = None,
    *,
    designs: Any = None,
    threads: Optional[int] = None,
    **options: Any,
) -> SweepResult:
    """Runs a model once per design and measures each run, on a pool of ``threads``
    threads (every core by default), with the GIL released.

    Give either ``vary``, parameters of the built model and their values (every
    combination is run, see :func:`grid`), or ``designs``, a table of runs (a DataFrame
    or a mapping of equal-length columns named by parameter). ``metrics`` are the command
    line's (``"max(abs(motor.la.i))"``, ``"final(wheel.flange_a.w)"``, ...; by default
    ``final`` of each variable the model records). ``options`` are those of
    :func:`simulate`. The model is built once and its compiled modes serve every run. A
    run that fails gives its error in ``errors`` and NaN metrics; if every run fails,
    :class:`SimulationError` is raised.
    """
    if (vary is None) == (designs is None):
        raise TypeError("give either vary (a grid of values) or designs (a table of runs)")
    system = _system(model)
    paths, matrix = design_matrix(grid(vary) if vary is not None else designs)
    part = system.sweep(paths, matrix, list(metrics or []), options, threads)
    return checked(system, SweepResult._from_native(paths, matrix, [part]))
