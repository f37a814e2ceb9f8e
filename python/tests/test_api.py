"""The Python API: shapes and dtypes, bit-identity with the command line, exceptions,
the GIL, KeyboardInterrupt, progress, ranges and sums."""

import _thread
import pickle
import subprocess
import threading
import time

import numpy as np
import pytest

import weld


def bits(a):
    """The array's float32 bits, for comparisons that tell -0 from 0 and see every ulp."""
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


# --- shapes, dtypes, attributes -----------------------------------------------------


def test_image_is_float32_rows_by_columns_by_rgb():
    scene = weld.load("smallvcm-1")
    assert scene.resolution == (512, 512)
    assert scene.light_count >= 1
    lo, hi = scene.bounds
    assert all(a < b for a, b in zip(lo, hi))
    assert scene.camera["projection"] == "perspective"
    r = scene.render(iterations=2, resolution=(20, 12))
    assert r.image.shape == (12, 20, 3)
    assert r.image.dtype == np.float32
    assert r.image.flags["C_CONTIGUOUS"]
    assert not r.image.flags["WRITEABLE"]
    assert r.iterations == 2 and r.seconds > 0 and r.dropped == 0
    assert np.isfinite(r.image).all() and r.image.mean() > 0
    assert r.sums.iterations == 2 and (r.sums.width, r.sums.height) == (20, 12)
    assert r.sums.variance().shape == (12, 20, 3)
    assert "max_path_length" in weld.Scene.options()
    assert {"smallvcm-1", "cornell"} <= {n for n, _ in weld.scenes()}


def test_techniques_are_keyed_by_family_and_vertex_counts_and_add_up():
    r = weld.load("smallvcm-1").render(
        "vcm", iterations=1, resolution=(16, 12), techniques=True, unweighted=True,
        radius_factor=0.05,
    )
    t = r.techniques()
    assert t and all(k[0] in ("vc", "vm") for k in t)
    assert all(isinstance(k[1], int) and isinstance(k[2], int) for k in t)
    assert any(k[0] == "vm" for k in t)
    for img in t.values():
        assert img.shape == (12, 16, 3) and img.dtype == np.float32
    total = sum(img.astype(np.float64) for img in t.values())
    np.testing.assert_allclose(total, r.image, rtol=1e-4, atol=1e-6)
    assert set(r.techniques(unweighted=True)) == set(t)


def test_read_and_write_round_trip(tmp_path):
    img = np.random.default_rng(1).random((5, 7, 3), dtype=np.float32)
    for ext in ("pfm", "exr"):
        path = tmp_path / f"x.{ext}"
        weld.write(path, img)
        back = weld.read(path)
        assert back.shape == (5, 7, 3) and back.dtype == np.float32
        assert np.array_equal(bits(back), bits(img)), ext
    # Any array-like of numbers; float64 is converted.
    weld.write(tmp_path / "y.pfm", img.astype(np.float64).tolist())
    assert np.array_equal(bits(weld.read(tmp_path / "y.pfm")), bits(img))


# --- the same pixels as the command line --------------------------------------------


CLI_CASES = [
    # (scene, python keywords, command-line arguments)
    ("smallvcm-1", dict(algorithm="vcm", iterations=3, resolution=(24, 16), seed=7),
     ["-a", "vcm", "-i", "3", "-r", "24x16", "--seed", "7"]),
    ("smallvcm-2", dict(algorithm="bpt", iterations=2, resolution="16x16", max_path_length=4,
                        mis_power=2.0, threads=1),
     ["-a", "bpt", "-i", "2", "-r", "16x16", "--max-path-length", "4", "--mis-power", "2",
      "--threads", "1"]),
    ("cornell:light-sun+small-glass", dict(algorithm="pt", iterations=2, resolution=(16, 12),
                                           rfilter="tent", camera="orthographic"),
     ["-a", "pt", "-i", "2", "-r", "16x12", "--rfilter", "tent", "--camera", "orthographic"]),
    ("smallvcm-1", dict(iterations=2, resolution=(16, 16), memory_efficient=True,
                        radius_factor=0.01, radius_alpha=0.5),
     ["-i", "2", "-r", "16x16", "--memory-efficient", "--radius-factor", "0.01",
      "--radius-alpha", "0.5"]),
    ("smallvcm-0", dict(algorithm="ppm", iterations=2, resolution=(16, 16), radius_mode="pixel",
                        radius_scale=1.5, light_paths=100, min_path_length=2),
     ["-a", "ppm", "-i", "2", "-r", "16x16", "--radius-mode", "pixel", "--radius-scale", "1.5",
      "--light-paths", "100", "--min-path-length", "2"]),
]


@pytest.mark.parametrize("scene,kwargs,args", CLI_CASES)
def test_same_pixels_as_the_command_line(weld_bin, tmp_path, scene, kwargs, args):
    out = tmp_path / "cli.pfm"
    subprocess.run([weld_bin, "render", scene, *args, "-o", str(out)], check=True,
                   capture_output=True)
    loaded = weld.load(scene)
    expected = bits(weld.read(out))
    # The second render reuses the scene built for the first's camera set-up.
    for _ in range(2):
        assert np.array_equal(bits(loaded.render(**kwargs).image), expected)


def test_scene_file_with_parameters_matches_the_command_line(weld_bin, tmp_path, scene_file):
    out = tmp_path / "cli.pfm"
    subprocess.run([weld_bin, "render", str(scene_file), "-D", "w=10", "-a", "vcm",
                    "-o", str(out)], check=True, capture_output=True)
    scene = weld.load(scene_file, w=10)
    assert scene.resolution == (10, 8)
    r = scene.render("vcm")
    assert r.iterations == 2  # the file's sample count, as on the command line
    assert np.array_equal(bits(r.image), bits(weld.read(out)))


def test_thread_count_does_not_change_the_image():
    scene = weld.load("smallvcm-1")
    a = scene.render(iterations=2, resolution=(16, 16), threads=1)
    b = scene.render(iterations=2, resolution=(16, 16), threads=3)
    assert np.array_equal(bits(a.image), bits(b.image))


# --- ranges and sums ----------------------------------------------------------------


def test_merged_ranges_equal_the_whole_render_bit_for_bit():
    scene = weld.load("smallvcm-1")
    opts = dict(algorithm="vcm", resolution=(16, 12), seed=3)
    whole = scene.render(iterations=5, **opts)
    parts = [scene.render(iterations=n, first_iteration=f, **opts) for f, n in ((3, 2), (0, 3))]
    assert [p.first_iteration for p in parts] == [3, 0]
    merged = pickle.loads(pickle.dumps(parts[0].sums))  # shipped, as Ray does
    merged.merge(parts[1].sums)
    assert merged.iterations == 5
    assert np.array_equal(bits(merged.image()), bits(whole.image))
    back = weld.Sums.from_bytes(merged.to_bytes())
    assert np.array_equal(bits(back.image()), bits(whole.image))
    assert merged.ranges == [(0, 5)] and back.ranges == [(0, 5)]
    # The checks of `weld merge`: overlapping ranges and other settings are refused.
    with pytest.raises(ValueError, match="overlap"):
        merged.merge(parts[1].sums)
    other_seed = scene.render(iterations=1, first_iteration=5, **dict(opts, seed=7))
    with pytest.raises(ValueError, match="seed"):
        merged.merge(other_seed.sums)
    assert merged.iterations == 5


# --- exceptions ---------------------------------------------------------------------


def test_scene_file_errors_are_scene_errors_with_their_location(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text('<scene version="3.0.0">\n  <shape type="sphere">\n</scene>\n')
    with pytest.raises(weld.SceneError) as e:
        weld.load(bad)
    assert e.value.file == str(bad)
    assert e.value.line >= 2 and e.value.column >= 1
    assert e.value.message and e.value.message in str(e.value)
    assert isinstance(e.value, ValueError)
    unsupported = tmp_path / "unsupported.xml"
    unsupported.write_text('<scene version="3.0.0">\n  <shape type="sphere">'
                           '<bsdf type="no-such-bsdf"/></shape>\n'
                           '  <emitter type="constant"/>\n</scene>\n')
    with pytest.raises(weld.SceneError) as e:
        weld.load(unsupported)
    assert e.value.line == 2
    weld.load(unsupported, lenient=True)  # a stand-in, with a warning
    with pytest.raises(weld.SceneError):
        weld.load("no-such-scene")


def test_missing_files_are_os_errors(tmp_path):
    with pytest.raises(OSError):
        weld.load(tmp_path / "missing.xml")
    with pytest.raises(OSError):
        weld.read(tmp_path / "missing.pfm")
    with pytest.raises(OSError):
        weld.write(tmp_path / "no-dir" / "x.pfm", np.zeros((2, 2, 3), np.float32))


@pytest.mark.parametrize(
    "kwargs,words",
    [
        (dict(no_such_option=1), "no_such_option"),
        (dict(max_path_length=0), "max_path_length"),
        (dict(max_path_length="ten"), "max_path_length"),
        (dict(max_path_length=True), "max_path_length"),
        (dict(memory_efficient="yes"), "memory_efficient"),
        (dict(radius_mode="sideways"), "radius_mode"),
        (dict(mis_power=float("nan")), "mis_power"),
        (dict(iterations=0), "iterations"),
        (dict(iterations=2.5), "iterations"),
        (dict(time=-1), "time"),
        (dict(resolution=(0, 5)), "resolution"),
        (dict(resolution=(4, 4, 4)), "resolution"),
        (dict(resolution="big"), "resolution"),
        (dict(seed=-1), "seed"),
        (dict(threads=0), "threads"),
        (dict(algorithm="raytrace"), "raytrace"),
        (dict(rfilter="blurry"), "rfilter"),
        (dict(camera="fisheye"), "camera"),
        (dict(light_paths=[1]), "light_paths"),
        (dict(output="x.png"), "output"),
        (dict(algorithm="pt", techniques=True), "techniques"),
        (dict(unweighted=True), "unweighted"),
    ],
)
def test_bad_options_are_value_errors_naming_the_option(kwargs, words):
    with pytest.raises(ValueError) as e:
        weld.load("smallvcm-0").render(**kwargs)
    assert not isinstance(e.value, weld.SceneError)
    assert words in str(e.value)


def test_other_bad_values_are_value_errors(tmp_path):
    with pytest.raises(ValueError, match="shape"):
        weld.write(tmp_path / "x.pfm", np.zeros((4, 4), np.float32))
    with pytest.raises(ValueError, match="shape"):
        weld.write(tmp_path / "x.pfm", np.zeros((4, 4, 4), np.float32))
    with pytest.raises(ValueError):
        weld.write(tmp_path / "x.bmp", np.zeros((4, 4, 3), np.float32))
    bad = tmp_path / "bad.pfm"
    bad.write_bytes(b"PF\n2 2\n-1.0\n")
    with pytest.raises(ValueError):
        weld.read(bad)
    r = weld.load("smallvcm-0").render(iterations=1, resolution=(4, 4))
    with pytest.raises(ValueError, match="techniques=True"):
        r.techniques()
    other = weld.load("smallvcm-0").render(iterations=1, resolution=(5, 4))
    with pytest.raises(ValueError, match="Sums.merge"):
        r.sums.merge(other.sums)
    data = r.sums.to_bytes()
    for broken in (b"", b"nonsense", data[:-1], data + b"x", data[:10] + b"\xff" * 30):
        with pytest.raises(ValueError, match="Sums.from_bytes"):
            weld.Sums.from_bytes(broken)


# --- the GIL, progress, KeyboardInterrupt --------------------------------------------


def test_the_gil_is_released_while_rendering():
    scene = weld.load("smallvcm-1")
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    try:
        start = time.perf_counter()
        r = scene.render(time=0.6, resolution=(64, 64), threads=1)
        end = time.perf_counter()
    finally:
        stop.set()
        t.join()
    during = [x for x in ticks if start < x < end]
    assert r.seconds >= 0.6
    # The other thread ran all through the render (a held GIL would let it tick only
    # between the calling thread's slices, not every few milliseconds).
    assert len(during) > 50, len(during)
    gaps = np.diff([start, *during, end])
    assert gaps.max() < 0.25, gaps.max()


def test_progress_is_called_after_every_iteration_on_the_calling_thread():
    seen = []
    caller = threading.get_ident()
    r = weld.load("smallvcm-0").render(
        iterations=4, resolution=(8, 8),
        progress=lambda i, s: seen.append((i, s, threading.get_ident())),
    )
    assert [i for i, _, _ in seen] == [1, 2, 3, 4]
    assert all(tid == caller for _, _, tid in seen)
    assert all(a[1] <= b[1] for a, b in zip(seen, seen[1:]))
    assert seen[-1][1] <= r.seconds


def test_an_exception_in_the_progress_callback_stops_the_render_and_propagates():
    calls = []

    def progress(i, s):
        calls.append(i)
        if i == 2:
            raise ZeroDivisionError("from the callback")

    with pytest.raises(ZeroDivisionError, match="from the callback"):
        weld.load("smallvcm-0").render(iterations=10**6, resolution=(8, 8), progress=progress)
    assert calls == [1, 2]


def test_keyboard_interrupt_stops_a_long_render_and_raises():
    scene = weld.load("smallvcm-1")
    timer = threading.Timer(0.3, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            # Far more iterations than the test waits for, at a size where one iteration
            # takes long enough that the interrupt lands within one.
            scene.render(iterations=10**6, resolution=(256, 256), threads=1)
    finally:
        timer.cancel()
    assert time.perf_counter() - start < 10
    # The module still works afterwards.
    assert scene.render(iterations=1, resolution=(4, 4)).iterations == 1
