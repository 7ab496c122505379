"""Type hints of the native module (Rust, PyO3). Use the functions of ``clutchwork``."""

from os import PathLike
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np

class System:
    """A model, built and ready to run: from ``load``, ``loads`` or ``Model.build``.
    It pickles as its text and is rebuilt when unpickled."""

    @property
    def name(self) -> str:
        """The model's name."""
    @property
    def path(self) -> str:
        """The file it was read from (or the name given to its text)."""
    @property
    def variables(self) -> Dict[str, str]:
        """Every variable and its unit, in the model's order."""
    @property
    def parameters(self) -> Dict[str, float]:
        """Every parameter of the built model and its value (SI)."""
    @property
    def options(self) -> Dict[str, Any]:
        """The run options of the file's ``[simulation]`` table."""
    @property
    def warnings(self) -> List[str]:
        """What the model's files give but the model does not use."""
    def unit(self, path: str) -> str:
        """The unit of a variable or parameter."""
    @property
    def cache_budget(self) -> int:
        """The budget in bytes of the cache of compiled modes (``set_cache_budget``)."""
    def set_cache_budget(self, bytes: int) -> None:
        """Bounds in bytes what the compiled modes a run meets may keep (128 MiB to start
        with): beyond it the least recently used are dropped, and compiled again if met
        again; 0 keeps only what a run is using. Results do not depend on it."""
    @property
    def cached_bytes(self) -> int:
        """What the cache holds now, in bytes (estimated as its budget counts them)."""
    def simulate(self, options: Dict[str, Any], params: Dict[str, float]) -> Dict[str, Any]:
        """One run; use ``clutchwork.simulate``."""
    def _time_runs(
        self, options: Dict[str, Any], params: Dict[str, float], repeats: int
    ) -> List[float]:
        """The times (s) of runs measured in Rust alone, for the benchmark."""
    def sweep(
        self,
        paths: List[str],
        values: np.ndarray,
        metrics: List[str],
        options: Dict[str, Any],
        threads: Optional[int] = None,
    ) -> Tuple[List[str], np.ndarray, List[Optional[str]]]:
        """Runs each row of ``values``; use ``clutchwork.sweep``."""

def load(path: Union[str, PathLike], set: List[str]) -> System: ...
def loads(text: str, path: Union[str, PathLike], set: List[str]) -> System: ...
def list_types() -> Dict[str, str]: ...
