"""clutchwork: hybrid (event-driven) drivetrain dynamics from Python.

Read a model file, or compose a model in Python, run it, and analyse the result with
numpy, pandas or polars::

    import clutchwork as cw

    model = cw.load("lockup.toml")                       # or cw.loads(text), cw.Model(...)
    result = cw.simulate(model, stop=2.0)                # the run releases the GIL
    result["wheel.w"], result.units["wheel.w"]           # numpy samples, "rad/s"
    result.events[1].energy_lost                         # the lock-up's dissipation (J)
    df = result.to_pandas()

    s = cw.sweep(model, vary={"wheel.J": [60, 90, 120]}, metrics=["final(wheel.w)"])
    s.to_pandas()

Large sweeps run on a Dask cluster with :func:`clutchwork.dask.sweep`. Every error is a
:class:`clutchwork.Error` carrying the command line's message (file:line:column at fault).
"""

from ._api import (
    ModelLike,
    ModelWarning,
    SimulationWarning,
    System,
    grid,
    list_types,
    load,
    loads,
    simulate,
    sweep,
)
from ._errors import ArgumentError, Error, ModelError, SimulationError
from ._model import Model
from ._result import ComponentEnergy, EnergyLedger, Event, SimResult, SweepResult, Transition

__all__ = [
    "ArgumentError",
    "ComponentEnergy",
    "EnergyLedger",
    "Error",
    "Event",
    "Model",
    "ModelError",
    "ModelLike",
    "ModelWarning",
    "SimulationWarning",
    "SimResult",
    "SimulationError",
    "SweepResult",
    "System",
    "Transition",
    "grid",
    "list_types",
    "load",
    "loads",
    "simulate",
    "sweep",
]
