"""Hostile values through the Python API: sums merged with themselves, integers out of
range for any keyword, crafted sums whose checksum is right but whose meaning is not,
thread counts beyond the machine, and renders whose estimates are all dropped. Each is
a ValueError naming what is wrong, never a RuntimeError or a bare OverflowError."""

import hashlib
import struct

import pytest

import weld


def small():
    return weld.load("smallvcm-0").render(iterations=2, resolution=(6, 4), algorithm="pt")


def test_sums_merged_with_themselves_are_value_errors():
    r = small()
    before = r.sums.to_bytes()
    with pytest.raises(ValueError, match="Sums.merge"):
        r.sums.merge(r.sums)
    s = r.sums
    with pytest.raises(ValueError, match="Sums.merge"):
        s.merge(s)
    # A copy of the same iterations overlaps them.
    with pytest.raises(ValueError, match="overlap"):
        s.merge(weld.Sums.from_bytes(before))
    assert s.to_bytes() == before


@pytest.mark.parametrize(
    "name, value",
    [
        ("first_iteration", 2**64 - 1),
        ("first_iteration", 2**64),
        ("first_iteration", -5),
        ("first_iteration", 2**200),
        ("first_iteration", "x"),
        ("first_iteration", True),
        ("iterations", -5),
        ("iterations", 2**64),
        ("seed", -1),
        ("seed", 2**64),
        ("threads", -1),
        ("threads", 2**64),
        ("threads", 100_000),
        ("max_path_length", -5),
        ("max_path_length", 2**64),
        ("min_path_length", -1),
        ("light_paths", 2**64 - 1),
        ("light_paths", -3),
        ("time", 10**400),
        ("resolution", (2**64, 4)),
        ("resolution", (-4, 4)),
    ],
)
def test_out_of_range_integers_are_value_errors_naming_the_option(name, value):
    scene = weld.load("smallvcm-0")
    kwargs = {"iterations": 1, "resolution": (4, 4), name: value}
    with pytest.raises(Exception) as e:
        scene.render(**kwargs)
    assert type(e.value) is ValueError, f"{name}={value!r}: {type(e.value).__name__}: {e.value}"
    assert name in str(e.value), f"{name}={value!r}: {e.value}"
    assert len(str(e.value)) < 300, f"{name}={value!r}: {e.value}"


def test_the_largest_first_iterations_that_fit_render():
    r = weld.load("smallvcm-0").render(
        iterations=2, resolution=(4, 4), first_iteration=2**64 - 3
    )
    assert r.first_iteration == 2**64 - 3
    assert r.sums.ranges == [(2**64 - 3, 2**64 - 1)]


def radiance_offset(b):
    """Where the first radiance sum of a state's bytes is (the layout of
    docs/distributed.md)."""
    ranges, channels, fingerprint = struct.unpack_from("<III", b, 36)
    at = 48 + 16 * ranges + fingerprint
    for _ in range(channels):
        (n,) = struct.unpack_from("<I", b, at)
        at += 4 + n + 4
    return at


def crafted(data, value):
    """`data` (a state's bytes) with its first radiance sum replaced by `value` and the
    checksum recomputed."""
    b = bytearray(data)
    struct.pack_into("<dd", b, radiance_offset(b), value, 0.0)
    b[-32:] = hashlib.sha256(bytes(b[:-32])).digest()
    return bytes(b)


def test_crafted_sums_are_value_errors():
    data = small().sums.to_bytes()
    # The layout is right: the sum as it was reads back.
    (hi,) = struct.unpack_from("<d", data, radiance_offset(data))
    assert weld.Sums.from_bytes(crafted(data, hi)).iterations == 2
    for value, words in ((-6.6, "negative"), (1e39, "f32")):
        with pytest.raises(ValueError, match="Sums.from_bytes") as e:
            weld.Sums.from_bytes(crafted(data, value))
        assert words in str(e.value)


def test_renders_of_dropped_estimates_are_value_errors(tmp_path):
    path = tmp_path / "dropped.xml"
    path.write_text(
        """<scene version="3.0.0">
<sensor type="perspective">
  <transform name="to_world"><lookat origin="0,0,0.02" target="0,0,0" up="0,1,0"/></transform>
  <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
</sensor>
<emitter type="point"><point name="position" x="0" y="0" z="0.001"/><rgb name="intensity" value="2e37"/></emitter>
<shape type="rectangle"><transform name="to_world"><scale value="10"/></transform></shape>
</scene>
"""
    )
    with pytest.raises(ValueError, match="dropped"):
        weld.load(str(path)).render(iterations=2, algorithm="lt")
