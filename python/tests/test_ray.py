"""weld.ray with a local Ray (skipped, saying so, where Ray is not installed)."""

import numpy as np
import pytest

import weld

ray = pytest.importorskip(
    "ray", reason="ray is not installed (pip install './python[ray]'): skipping weld.ray's test"
)

import weld.ray as wray  # noqa: E402


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_ranges_cover_the_iterations_contiguously():
    assert wray.ranges(7, 3) == [(0, 3), (3, 2), (5, 2)]
    with pytest.raises(ValueError):
        wray.ranges(2, 3)


def test_distributed_render_equals_one_render(local_ray):
    opts = dict(algorithm="vcm", resolution=(24, 16), seed=5, max_path_length=6, threads=1)
    r = wray.render("smallvcm-1", 7, 3, **opts)
    whole = weld.load("smallvcm-1").render(iterations=7, **opts)
    assert r.iterations == 7 and len(r.seconds) == 3
    assert np.array_equal(r.image.view(np.uint32), whole.image.view(np.uint32))
    np.testing.assert_allclose(r.image, whole.image, rtol=1e-12, atol=0)


def test_distributed_render_of_a_file_with_parameters(local_ray, scene_file):
    r = wray.render(str(scene_file), 4, 2, params={"w": 10}, algorithm="bpt", threads=1)
    whole = weld.load(scene_file, w=10).render("bpt", iterations=4, threads=1)
    assert r.image.shape == (8, 10, 3)
    assert np.array_equal(r.image.view(np.uint32), whole.image.view(np.uint32))
