"""Shared fixtures: a small scene file, and the command line's binary for the
bit-identity tests (WELD_BIN, else the repository's target/release/weld)."""

import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

SCENE = """<scene version="3.0.0">
  <default name="w" value="12"/>
  <integrator type="path"><integer name="max_depth" value="5"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="2"/></sampler>
    <film type="hdrfilm"><integer name="width" value="$w"/><integer name="height" value="8"/></film>
  </sensor>
  <shape type="sphere"><bsdf type="diffuse"/></shape>
  <shape type="sphere"><point name="center" x="1.5" y="1" z="0"/><float name="radius" value="0.3"/>
    <emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>
  <emitter type="constant"><rgb name="radiance" value="0.2"/></emitter>
</scene>
"""


@pytest.fixture
def scene_file(tmp_path):
    """A small Mitsuba scene (a diffuse sphere, a sphere light, a constant environment)
    with a width parameter $w (default 12; 8 rows, 2 samples per pixel)."""
    path = tmp_path / "sphere.xml"
    path.write_text(SCENE)
    return path


@pytest.fixture(scope="session")
def weld_bin():
    """The `weld` binary, or a skip saying why there is none."""
    candidates = [os.environ.get("WELD_BIN"), ROOT / "target" / "release" / "weld"]
    for c in candidates:
        if c and pathlib.Path(c).is_file() and os.access(c, os.X_OK):
            return str(c)
    found = shutil.which("weld")
    if found:
        return found
    pytest.skip(
        "no weld binary (cargo build --release, or set WELD_BIN): "
        "skipping the bit-identity tests against the command line"
    )
