"""Type stubs of the Rust extension `liquidsim._native` (python/src/lib.rs). Use the wrappers
in `liquidsim` rather than these functions."""

from typing import Callable, Dict, List, Optional, Tuple

import numpy as np

__version__: str

class LiquidsimError(Exception):
    """An error of liquidsim; the message is the CLI's (file, line, field, problem)."""

class SceneError(LiquidsimError):
    """A scene that cannot be used."""

    file: str
    line: Optional[int]
    column: Optional[int]
    field: str
    message: str

def render(
    scene: str,
    is_text: bool,
    width: Optional[int] = None,
    height: Optional[int] = None,
    spp: Optional[int] = None,
    seed: Optional[int] = None,
    backend: str = "auto",
) -> Tuple[str, Dict[str, np.ndarray]]: ...
def read_sample(dir: str) -> Tuple[str, Dict[str, np.ndarray]]: ...
def read_manifest(dataset: str) -> List[str]: ...
def read_sequence(dir: str) -> Tuple[List[str], Dict[str, np.ndarray]]: ...
def point_cloud(depth: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray: ...
def generate(
    sweep: str,
    out: str,
    shard: Optional[str] = None,
    limit: Optional[int] = None,
    yes: bool = False,
    backend: str = "auto",
    progress: Optional[Callable[[int, int], None]] = None,
) -> Dict[str, float]: ...
def estimate_fill(
    path: str,
    run: Optional[int] = None,
    model: Optional[str] = None,
    cup_bottom_m: Optional[float] = None,
) -> str: ...
def estimate_viscosity(path: str, model: str) -> str: ...
def evaluate_fill(
    dataset: str,
    out: str,
    predictions: Optional[str] = None,
    train: Optional[str] = None,
    cup_bottom_m: Optional[float] = None,
) -> str: ...
def evaluate_viscosity(
    dataset: str, out: str, predictions: Optional[str] = None, tests: List[str] = ...
) -> str: ...
