"""Weld, a physically based renderer built around vertex connection and merging (VCM).

    >>> import weld
    >>> scene = weld.load("smallvcm-1")                 # a built-in scene, or a .xml file
    >>> r = scene.render("vcm", iterations=4, resolution=(256, 256))
    >>> r.image.shape, r.image.dtype                    # linear RGB, rows top to bottom
    ((256, 256, 3), dtype('float32'))
    >>> weld.write("smallvcm-1.exr", r.image)

Render options are the command line's (``weld render --help``) in snake_case:
``max_path_length``, ``min_path_length``, ``radius_factor``, ``radius_alpha``,
``radius_mode``, ``radius_scale``, ``mis_power``, ``memory_efficient``,
``light_paths``, ``rfilter``, ``camera`` (``Scene.options()`` lists them). The same seed
and options give the same pixels as the command line, bit for bit, whatever the thread
count.

Errors: :class:`SceneError` (a ``ValueError``) for scene files, ``ValueError`` for bad
options and values, ``OSError`` for files. Ctrl-C stops a render within the iteration
in progress and raises ``KeyboardInterrupt``. :mod:`weld.ray` spreads a render's
iterations over a Ray cluster.
"""

from typing import Any

import numpy as _np

from . import _weld
from ._weld import ALGORITHMS, Render, Scene, Sums, load, read, scenes
from .errors import SceneError

__all__ = [
    "ALGORITHMS",
    "Render",
    "Scene",
    "SceneError",
    "Sums",
    "load",
    "read",
    "scenes",
    "write",
]


def write(path: Any, image: Any) -> None:
    """Writes an (H, W, 3) image (linear RGB, rows top to bottom) to ``path``.

    The extension picks the format: ``.exr`` and ``.pfm`` (linear float), ``.hdr``
    (RGBE), ``.png`` (sRGB, clamped). Any array-like of numbers is accepted (converted to
    float32). The file is written to a temporary file beside it and renamed, so no reader
    sees half an image. Raises ValueError for a bad shape or extension, OSError where
    the file cannot be written.
    """
    array = _np.ascontiguousarray(image, dtype=_np.float32)
    if array.ndim != 3:
        raise ValueError(
            f"write: expected an array of shape (H, W, 3), got shape {array.shape}"
        )
    _weld.write(path, array)
