"""Runs the ``python`` blocks of docs/python.md and of README.md, so that the
walkthroughs cannot drift from the package.

Each document's blocks run in order in one namespace (a block continues the previous
one, as in a notebook), in a temporary directory, so the files they write stay there.
Blocks tagged ``py`` (Ray, files outside the repository) are not run. The test skips,
saying so, where the compiled extension is not installed.
"""

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOCUMENTS = [ROOT / "docs" / "python.md", ROOT / "README.md"]
BLOCK = re.compile(r"^```python[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)


def python_blocks(text):
    """The source of each block tagged exactly ``python``, in order."""
    return [m.group(1) for m in BLOCK.finditer(text)]


def test_blocks_are_found():
    text = "x\n```python\na = 1\n```\n```py\nimport ray\n```\n```python\nb = a\n```\n"
    assert python_blocks(text) == ["a = 1\n", "b = a\n"]


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.name)
def test_python_blocks_of_the_docs_run(document, tmp_path, monkeypatch):
    try:
        import weld._weld  # noqa: F401
    except ImportError as e:
        pytest.skip(f"the weld extension is not installed (pip install ./python): {e}")
    blocks = python_blocks(document.read_text(encoding="utf-8"))
    assert blocks, f"no python blocks in {document}"
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__docs__"}
    for i, source in enumerate(blocks):
        code = compile(source, f"{document.name}, python block {i + 1}", "exec")
        exec(code, namespace)
