"""Type stubs of the compiled module weld._weld (re-exported by ``weld``)."""

import os
from typing import Any, Callable, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

ImageArray = npt.NDArray[np.float32]
"""float32 (H, W, 3): linear RGB, rows top to bottom."""

Vec3 = Tuple[float, float, float]

ALGORITHMS: List[str]
"""The algorithms' names: el pt lt ppm bpm bpt vcm."""

def load(
    scene: Union[str, "os.PathLike[str]"], lenient: bool = False, **params: Any
) -> Scene:
    """Loads a built-in scene (``weld.scenes()``, ``"cornell:FLAG+FLAG"``) or a Mitsuba
    scene file; keywords set the file's ``$NAME`` parameters (``-D NAME=VALUE``).

    Raises SceneError (scene files), ValueError (names, parameters), OSError (files)."""

def scenes() -> List[Tuple[str, str]]:
    """The built-in scenes as (name, description)."""

def read(path: Union[str, "os.PathLike[str]"]) -> ImageArray:
    """Reads .pfm, .exr, .hdr or .png into a float32 (H, W, 3) array."""

def write(path: Union[str, "os.PathLike[str]"], image: ImageArray) -> None:
    """Writes a float32 (H, W, 3) array; the extension picks the format."""

class Scene:
    """A loaded scene, built at its default resolution and camera."""

    @property
    def name(self) -> str: ...
    @property
    def resolution(self) -> Tuple[int, int]:
        """Default (width, height): the file's film, or 512 x 512."""
    @property
    def camera(self) -> Dict[str, Any]:
        """position, forward, right, up, projection, and fov (degrees) or pixel_size."""
    @property
    def light_count(self) -> int: ...
    @property
    def bounds(self) -> Tuple[Vec3, Vec3]:
        """((min x, y, z), (max x, y, z)) of the geometry."""
    @property
    def bounding_sphere(self) -> Tuple[Vec3, float]: ...
    @staticmethod
    def options() -> List[str]:
        """The render options accepted as keywords (the command line's, snake_case)."""
    def render(
        self,
        algorithm: Optional[str] = None,
        iterations: Optional[int] = None,
        time: Optional[float] = None,
        resolution: Union[None, Tuple[int, int], str] = None,
        seed: Optional[int] = None,
        threads: Optional[int] = None,
        progress: Optional[Callable[[int, float], Any]] = None,
        techniques: bool = False,
        unweighted: bool = False,
        first_iteration: int = 0,
        *,
        max_path_length: Optional[int] = ...,
        min_path_length: Optional[int] = ...,
        radius_factor: Optional[float] = ...,
        radius_alpha: Optional[float] = ...,
        radius_mode: Optional[str] = ...,
        radius_scale: Optional[float] = ...,
        mis_power: Optional[float] = ...,
        memory_efficient: bool = ...,
        light_paths: Optional[int] = ...,
        rfilter: Optional[str] = ...,
        camera: Optional[str] = ...,
        **options: Any,
    ) -> Render:
        """Renders with ``algorithm`` (el pt lt ppm bpm bpt vcm; None: vcm) for ``iterations``
        (default: the file's sample count, else 1) or ``time`` seconds (wins; at least one
        iteration). ``resolution`` (W, H) or "WxH" (default: the scene's). ``seed``: None
        is 1234. ``threads``:
        default all cores; the image is the same whatever the count. ``progress`` is
        called after every iteration with (iterations, seconds). ``techniques=True``
        records per-technique images (``Render.techniques()``). ``first_iteration``:
        global index of the first iteration (a range of a larger render, see
        ``Render.sums``). Other options: the command line's, snake_case; None means the
        default. The GIL is released while rendering; Ctrl-C raises KeyboardInterrupt
        within the iteration in progress. Raises ValueError for bad options."""

class Render:
    """A finished render."""

    @property
    def image(self) -> ImageArray:
        """The mean image (read-only; ``.copy()`` for a writable one)."""
    @property
    def iterations(self) -> int: ...
    @property
    def seconds(self) -> float: ...
    @property
    def dropped(self) -> int:
        """Estimates dropped as non-finite or negative (0 for a healthy scene)."""
    @property
    def algorithm(self) -> str: ...
    @property
    def first_iteration(self) -> int: ...
    @property
    def sums(self) -> Sums:
        """The per-pixel sums the image is the mean of."""
    def techniques(self, unweighted: bool = False) -> Dict[Tuple[str, int, int], ImageArray]:
        """Per-technique images keyed by ("vc" | "vm", s, t); needs techniques=True."""

class Sums:
    """Per-pixel sums of a render's iterations; picklable; merge disjoint ranges."""

    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def iterations(self) -> int: ...
    @property
    def channels(self) -> List[str]: ...
    @property
    def ranges(self) -> List[Tuple[int, int]]:
        """The global iteration ranges held, as (first, end) pairs."""
    def merge(self, other: Sums) -> None:
        """Adds the sums of disjoint iterations of the same render: the same scene and
        settings (fingerprint) and no overlap, as `weld merge` checks (ValueError
        otherwise, naming what differs)."""
    def image(self) -> ImageArray:
        """The mean image over the iterations."""
    def variance(self) -> ImageArray:
        """The per-pixel variance of the mean (zero below two iterations)."""
    def to_bytes(self) -> bytes:
        """The bytes of a Weld state file (`weld merge` reads them)."""
    @staticmethod
    def from_bytes(data: bytes) -> Sums: ...
