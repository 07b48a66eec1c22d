"""Type stubs of the `liquidsim` package (liquidsim/__init__.py holds the docstrings)."""

import os
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence as Seq, Union

import numpy as np

from ._native import LiquidsimError as LiquidsimError, SceneError as SceneError

__version__: str

PathLike = Union[str, os.PathLike[str]]
Predictions = Union[PathLike, Seq[Mapping[str, Any]]]

class Sample:
    meta: Dict[str, Any]
    path: Optional[Path]
    @property
    def rgb(self) -> Optional[np.ndarray]: ...
    @property
    def depth(self) -> Optional[np.ndarray]: ...
    @property
    def depth_mm(self) -> Optional[np.ndarray]: ...
    @property
    def ir(self) -> Optional[np.ndarray]: ...
    @property
    def depth_gt(self) -> Optional[np.ndarray]: ...
    @property
    def labels(self) -> Optional[np.ndarray]: ...
    @property
    def rgb_depth_gt(self) -> Optional[np.ndarray]: ...
    @property
    def rgb_labels(self) -> Optional[np.ndarray]: ...
    @property
    def has_sensor(self) -> bool: ...
    @property
    def files(self) -> Dict[str, np.ndarray]: ...
    def intrinsics(self, camera: str = "ir") -> np.ndarray: ...
    def T_world_camera(self, camera: str = "ir") -> np.ndarray: ...
    def point_cloud(self) -> np.ndarray: ...

def read_sample(path: PathLike) -> Sample: ...
def scene_toml(scene: Mapping[str, Any]) -> str: ...
def render(
    scene: Union[PathLike, str, Mapping[str, Any]],
    *,
    width: Optional[int] = None,
    height: Optional[int] = None,
    spp: Optional[int] = None,
    seed: Optional[int] = None,
    backend: str = "auto",
) -> Sample: ...

class Dataset:
    path: Path
    manifest: List[Dict[str, Any]]
    def __init__(self, path: PathLike) -> None: ...
    def __len__(self) -> int: ...
    def __getitem__(self, i: int) -> Sample: ...
    def __iter__(self) -> Iterator[Sample]: ...
    def sequence(self, i: int) -> Sequence: ...
    def select(self, **criteria: Any) -> Dataset: ...

class Sequence:
    path: Path
    truth: Dict[str, np.ndarray]
    record: Dict[str, Any]
    def __init__(self, path: PathLike) -> None: ...
    @property
    def fps(self) -> float: ...
    def __len__(self) -> int: ...
    def __getitem__(self, i: int) -> Sample: ...
    def __iter__(self) -> Iterator[Sample]: ...

def generate(
    sweep: PathLike,
    out: PathLike,
    shard: Optional[str] = None,
    limit: Optional[int] = None,
    *,
    progress: Optional[Callable[[int, int], None]] = None,
    backend: str = "auto",
    yes: bool = False,
) -> Dict[str, Any]: ...
def estimate_fill(
    path: PathLike,
    *,
    run: Optional[int] = None,
    model: Optional[PathLike] = None,
    cup_bottom_m: Optional[float] = None,
) -> Dict[str, Any]: ...
def estimate_viscosity(path: PathLike, *, model: PathLike) -> Dict[str, Any]: ...
def evaluate_fill(
    dataset: PathLike,
    predictions: Optional[Predictions] = None,
    *,
    train: Optional[PathLike] = None,
    cup_bottom_m: Optional[float] = None,
    out: Optional[PathLike] = None,
) -> Dict[str, Any]: ...
def evaluate_viscosity(
    dataset: PathLike,
    predictions: Optional[Predictions] = None,
    *,
    tests: Seq[PathLike] = (),
    out: Optional[PathLike] = None,
) -> Dict[str, Any]: ...
