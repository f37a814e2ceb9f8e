"""Distributed rendering on Ray: a render's iterations split into contiguous ranges, one
Ray task each, and their sums merged exactly.

    >>> import ray, weld.ray
    >>> ray.init(num_cpus=2)
    >>> r = weld.ray.render("scene.xml", iterations=64, parts=8, max_path_length=6)
    >>> r.image            # the image of scene.render(iterations=64), bit for bit

Every iteration's random streams and merging radius depend only on its global index, so
the ranges add up to the whole render; the sums
are kept as two-sum pairs of f64, so merging them in any order gives the same image as
one render. Ray is an optional dependency: ``pip install './python[ray]'``.
"""

from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

import weld


@dataclass
class Result:
    """A distributed render: its mean image, the merged sums and the parts' times."""

    image: np.ndarray
    """float32 (H, W, 3), linear, rows top to bottom."""
    iterations: int
    sums: "weld.Sums"
    seconds: List[float]
    """Each part's render time, in part order."""


def ranges(iterations: int, parts: int) -> List[Tuple[int, int]]:
    """``parts`` contiguous (first, count) ranges covering ``0..iterations``, their
    counts differing by at most one."""
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations: expected a positive integer, got {iterations!r}")
    if isinstance(parts, bool) or not isinstance(parts, int) or not 1 <= parts <= iterations:
        raise ValueError(
            f"parts: expected an integer in [1, iterations = {iterations}], got {parts!r}"
        )
    base, extra = divmod(iterations, parts)
    out = []
    first = 0
    for i in range(parts):
        count = base + (1 if i < extra else 0)
        out.append((first, count))
        first += count
    return out


def _render_range(
    scene: str,
    params: Dict[str, Any],
    lenient: bool,
    first: int,
    count: int,
    options: Dict[str, Any],
) -> Tuple["weld.Sums", float]:
    """One part: iterations ``first .. first + count`` of the render, from zero."""
    r = weld.load(scene, lenient=lenient, **params).render(
        iterations=count, first_iteration=first, **options
    )
    return r.sums, r.seconds


def render(
    scene_path: str,
    iterations: int,
    parts: int,
    *,
    params: Optional[Dict[str, Any]] = None,
    lenient: bool = False,
    num_cpus: Optional[float] = None,
    **options: Any,
) -> Result:
    """Renders ``iterations`` iterations of ``scene_path`` (a file or a built-in name) as
    ``parts`` Ray tasks of contiguous iteration ranges and merges their sums.

    ``params`` are the scene file's ``$NAME`` parameters (``weld.load``'s keywords);
    ``options`` are ``Scene.render``'s (``algorithm``, ``seed``, ``resolution``,
    ``threads``, ``max_path_length``, ...). ``num_cpus`` is each task's CPU request for
    Ray (by default ``threads``, else 1). Uses the running Ray (``ray.init()``), or
    starts a local one. The image equals ``weld.load(scene_path, **params).render(
    iterations=iterations, **options).image`` bit for bit.
    """
    try:
        import ray
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "weld.ray needs Ray: pip install './python[ray]' (or pip install ray)"
        ) from e
    for name in ("iterations", "time", "first_iteration", "progress", "techniques"):
        if name in options:
            raise ValueError(f"weld.ray.render: {name} cannot be given per part")
    if options.get("memory_efficient") and parts > 1:
        # Its iterations merge with the previous iteration's light vertices, which a part
        # that starts after 0 does not have (yet: the checkpoint work adds the restart).
        raise ValueError(
            "weld.ray.render: memory_efficient renders cannot be split into parts yet"
        )
    params = dict(params or {})
    # Validate everything here, before any task starts, so that errors are raised once
    # and as weld raises them.
    weld.load(scene_path, lenient=lenient, **params)
    spans = ranges(iterations, parts)
    cpus = num_cpus if num_cpus is not None else float(options.get("threads") or 1)
    task = ray.remote(num_cpus=cpus)(_render_range)
    refs = [
        task.remote(str(scene_path), params, lenient, first, count, options)
        for first, count in spans
    ]
    results = ray.get(refs)
    total = results[0][0]
    for sums, _ in results[1:]:
        total.merge(sums)
    return Result(
        image=total.image(),
        iterations=total.iterations,
        sums=total,
        seconds=[s for _, s in results],
    )
