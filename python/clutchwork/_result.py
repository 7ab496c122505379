"""Results of runs and sweeps, as numpy arrays with pandas and polars views."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple

import numpy as np


@dataclass(frozen=True)
class Transition:
    """One mode change at an event: ``component`` took ``transition`` from the mode
    ``from_mode`` to ``to_mode``."""

    component: str
    transition: str
    from_mode: str
    to_mode: str


@dataclass(frozen=True)
class Event:
    """One event of a run.

    ``kind`` is ``"initial"`` (consistent initialisation), ``"time"`` (a scheduled time)
    or ``"state"`` (a zero crossing, whose guards are ``causes``). ``impulses`` maps the
    through variables that jumped to their impulses (N·m·s, N·s, A·s); ``energy_lost`` is
    the stored energy just before the event minus just after (J).
    """

    time: float
    kind: str
    causes: Tuple[str, ...]
    transitions: Tuple[Transition, ...]
    impulses: Dict[str, float]
    energy_lost: float

    @classmethod
    def _from_native(cls, e: Mapping[str, Any]) -> "Event":
        return cls(
            time=e["time"],
            kind=e["kind"],
            causes=tuple(e["causes"]),
            transitions=tuple(Transition(**t) for t in e["transitions"]),
            impulses=dict(e["impulses"]),
            energy_lost=e["energy_lost"],
        )


@dataclass(frozen=True)
class ComponentEnergy:
    """One component's energy over a run (J): stored at the start and the end, taken in at
    its connectors (``port_work``), supplied from outside the model (sources), dissipated,
    lost at events (a clutch's lock-up), and the ``residual`` of its balance
    ``stored_end - stored_start - (port_work + supplied - dissipated - lost_at_events)``."""

    component: str
    stored_start: float
    stored_end: float
    port_work: float
    supplied: float
    dissipated: float
    lost_at_events: float
    residual: float


@dataclass(frozen=True)
class EnergyLedger:
    """A run's energy ledger: each component's entry, the energy that flowed through the
    model (``throughput``, J) and the sum of the residuals (J)."""

    components: Dict[str, ComponentEnergy]
    throughput: float
    residual: float

    @classmethod
    def _from_native(cls, e: Mapping[str, Any]) -> "EnergyLedger":
        return cls(
            components={c["component"]: ComponentEnergy(**c) for c in e["components"]},
            throughput=e["throughput"],
            residual=e["residual"],
        )

    @property
    def relative_residual(self) -> float:
        """The largest residual of any component, and of the whole, over the throughput."""
        if self.throughput == 0.0:
            return 0.0
        worst = max([abs(c.residual) for c in self.components.values()] + [abs(self.residual)])
        return worst / self.throughput


class SimResult:
    """The result of :func:`clutchwork.simulate`.

    ``time`` holds the sample times (an event instant appears twice: just before and just
    after it, as in Modelica result files); ``result["wheel.w"]`` is a variable's samples,
    aligned with ``time``. ``units`` maps each variable to its unit, ``events`` is the
    event log and ``stats`` the integrator's statistics (steps, rejected steps, Jacobian
    evaluations, time and state events, ...); ``energy`` is the energy ledger (``None`` for
    a result made without one); ``warnings`` what the run warned of, as the command line
    words it.
    """

    time: np.ndarray
    columns: Dict[str, np.ndarray]
    units: Dict[str, str]
    stats: Dict[str, int]

    def __init__(
        self,
        time: np.ndarray,
        columns: Dict[str, np.ndarray],
        units: Dict[str, str],
        events: List[Event],
        stats: Dict[str, int],
        energy: Optional[EnergyLedger] = None,
        warnings: Sequence[str] = (),
    ) -> None:
        self.time = time
        self.columns = columns
        self.units = units
        self.stats = stats
        self.energy = energy
        self.warnings: List[str] = list(warnings)
        self._events: Optional[List[Event]] = list(events)
        self._native_events: Sequence[Mapping[str, Any]] = ()

    @classmethod
    def _from_native(cls, raw: Mapping[str, Any]) -> "SimResult":
        variables = raw["variables"]
        result = cls(
            time=raw["time"],
            columns=dict(zip(variables, raw["columns"])),
            units=dict(zip(variables, raw["units"])),
            events=[],
            stats=dict(raw["stats"]),
            energy=EnergyLedger._from_native(raw["energy"]) if "energy" in raw else None,
            warnings=raw.get("warnings", ()),
        )
        # The events become Event objects when first read: most of a call's cost in
        # Python otherwise, for a run whose caller may never look at them.
        result._events, result._native_events = None, raw["events"]
        return result

    @property
    def events(self) -> List[Event]:
        """The event log, in order: each event's time, kind, causes, transitions,
        impulses and dissipated energy."""
        if self._events is None:
            self._events = [Event._from_native(e) for e in self._native_events]
            self._native_events = ()
        return self._events

    @property
    def variables(self) -> List[str]:
        """The recorded variables, in order."""
        return list(self.columns)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(
                f"the run did not record '{name}'; it recorded {', '.join(self.columns)}"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def __iter__(self) -> Iterator[str]:
        return iter(self.columns)

    def to_pandas(self) -> "Any":
        """The samples as a pandas DataFrame: a ``time`` column, then one per variable."""
        import pandas as pd

        return pd.DataFrame({"time": self.time, **self.columns})

    def to_polars(self) -> "Any":
        """The samples as a polars DataFrame: a ``time`` column, then one per variable."""
        import polars as pl

        return pl.DataFrame({"time": self.time, **self.columns})

    def __repr__(self) -> str:
        return (
            f"<SimResult: {len(self.time)} samples of {len(self.columns)} variables "
            f"from t = {self.time[0]:g} to {self.time[-1]:g} s, {len(self.events)} events>"
        )


class SweepResult:
    """The result of :func:`clutchwork.sweep`: one row per run.

    ``designs`` maps each varied parameter to its values, ``values`` each metric to its
    value per run (NaN where the run failed) and ``errors`` gives each run's error, or
    ``None``.
    """

    designs: Dict[str, np.ndarray]
    values: Dict[str, np.ndarray]
    errors: List[Optional[str]]

    def __init__(
        self,
        designs: Dict[str, np.ndarray],
        values: Dict[str, np.ndarray],
        errors: List[Optional[str]],
    ) -> None:
        self.designs = designs
        self.values = values
        self.errors = errors

    @classmethod
    def _from_native(
        cls,
        paths: Sequence[str],
        design: np.ndarray,
        parts: Sequence[Tuple[List[str], np.ndarray, List[Optional[str]]]],
    ) -> "SweepResult":
        """From the design matrix and the native sweep's parts, in order."""
        metrics = parts[0][0]
        table = np.concatenate([p[1] for p in parts]) if parts else np.empty((0, 0))
        return cls(
            designs={p: design[:, k] for k, p in enumerate(paths)},
            values={m: table[:, k] for k, m in enumerate(metrics)},
            errors=[e for p in parts for e in p[2]],
        )

    @property
    def metrics(self) -> List[str]:
        """The metrics, in order."""
        return list(self.values)

    @property
    def failed(self) -> int:
        """How many runs failed."""
        return sum(e is not None for e in self.errors)

    def __len__(self) -> int:
        return len(self.errors)

    def __getitem__(self, name: str) -> np.ndarray:
        """A parameter's values or a metric's values, by name."""
        if name in self.designs:
            return self.designs[name]
        return self.values[name]

    def _columns(self) -> Dict[str, Any]:
        return {**self.designs, **self.values, "error": self.errors}

    def to_pandas(self) -> "Any":
        """A pandas DataFrame: one column per parameter, one per metric, then ``error``."""
        import pandas as pd

        return pd.DataFrame(self._columns())

    def to_polars(self) -> "Any":
        """A polars DataFrame: one column per parameter, one per metric, then ``error``."""
        import polars as pl

        return pl.DataFrame(self._columns())

    def __repr__(self) -> str:
        return (
            f"<SweepResult: {len(self)} runs of {', '.join(self.designs) or 'no parameter'}; "
            f"{len(self.values)} metrics; {self.failed} failed>"
        )
