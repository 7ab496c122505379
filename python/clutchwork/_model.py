"""Composing a model in Python, for those who do not want a model file.

A :class:`Model` records components, connections and the rest exactly as a model file
states them, and is built as one (in the JSON form of the schema, one component per
line), so it reads, checks and fails as a file does: an error names the component, key
or connection at fault, and the line of :meth:`Model.to_json` it is on.
"""

from __future__ import annotations

import json
from typing import Any, Dict, List, Optional, Tuple

from . import _native


def _plain(value: Any) -> Any:
    """A value as JSON takes it (numpy scalars and arrays as numbers and lists)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


class Model:
    """A model composed in Python::

        m = clutchwork.Model("lockup")
        m.add("motor", "Inertia", J=0.5, w0="30 rpm")
        m.add("clutch", "IdealClutch")
        m.add("command", "BooleanSchedule", times=["1 s"])
        m.add("wheel", "Inertia", J="90 kg.m2")
        m.connect("motor.flange_b", "clutch.flange_a")
        m.connect("clutch.flange_b", "wheel.flange_a")
        m.connect("command.y", "clutch.engaged")
        m.simulation(stop=2, interval=0.01)
        result = clutchwork.simulate(m)

    Keys are those of the type (``clutchwork.list_types()``), numbers in SI or strings
    with units (``"30 rpm"``), as in a model file. Every method returns the model, so
    calls can be chained.
    """

    def __init__(self, name: str = "model") -> None:
        self.name = name
        self._components: Dict[str, Dict[str, Any]] = {}
        self._connections: List[Tuple[str, str]] = []
        self._includes: Dict[str, Dict[str, Any]] = {}
        self._expose: Dict[str, str] = {}
        self._initial: Dict[str, Any] = {}
        self._simulation: Dict[str, Any] = {}
        self._system: Optional[_native.System] = None

    def _changed(self) -> "Model":
        self._system = None
        return self

    def add(self, name: str, type: str, **keys: Any) -> "Model":
        """Adds a component of library type ``type`` (``"Inertia"``) with its keys."""
        self._components[name] = {"type": type, **_plain(keys)}
        return self._changed()

    def connect(self, a: str, *others: str) -> "Model":
        """Connects the connector ``a`` (``"motor.flange_b"``) to each of ``others``."""
        self._connections.extend((a, b) for b in others)
        return self._changed()

    def include(self, name: str, file: str, set: Optional[Dict[str, Any]] = None) -> "Model":
        """Includes the model file ``file`` as the subsystem ``name``, with its keys
        changed by ``set`` (``{"motor.J": 2}``)."""
        self._includes[name] = {"file": str(file), **({"set": _plain(set)} if set else {})}
        return self._changed()

    def expose(self, name: str, connector: str) -> "Model":
        """Offers ``connector`` as ``name`` to a model including this one."""
        self._expose[name] = connector
        return self._changed()

    def initial(self, variable: str, value: Any) -> "Model":
        """Sets the start value of ``variable`` (one whose start value is a parameter)."""
        self._initial[variable] = _plain(value)
        return self._changed()

    def simulation(self, **settings: Any) -> "Model":
        """Sets keys of the run, as a file's ``[simulation]`` table: ``start``, ``stop``,
        ``rtol``, ``atol``, ``solver``, ``interval``, ``times``, ``events_only``,
        ``max_step``, ``record``."""
        self._simulation.update(_plain(settings))
        return self._changed()

    def to_json(self) -> str:
        """The model as a model file (JSON; save it as ``NAME.json``)."""

        def table(key: str, items: Dict[str, Any]) -> List[str]:
            rows = [f"    {json.dumps(k)}: {json.dumps(v)}" for k, v in items.items()]
            return [f"  {json.dumps(key)}: {{", ",\n".join(rows), "  }"] if rows else []

        sections = [[f'  "name": {json.dumps(self.name)}']]
        sections.append(table("components", self._components))
        if self._connections:
            pairs = ",\n".join(f"    {json.dumps(list(c))}" for c in self._connections)
            sections.append(['  "connections": [', pairs, "  ]"])
        sections.append(table("include", self._includes))
        sections.append(table("expose", self._expose))
        sections.append(table("initial", self._initial))
        if self._simulation:
            sections.append([f'  "simulation": {json.dumps(self._simulation)}'])
        body = ",\n".join("\n".join(s) for s in sections if s)
        return "{\n" + body + "\n}\n"

    def build(self) -> _native.System:
        """Builds and checks the model (once until it is changed again)."""
        if self._system is None:
            path = f"<Model '{self.name}'>.json"
            self._system = _native.loads(self.to_json(), path, [])
        return self._system

    def __repr__(self) -> str:
        return (
            f"<Model '{self.name}': {len(self._components)} components, "
            f"{len(self._connections)} connections>"
        )
