"""Every docstring example of the installed ``routekit`` modules, the README's Python section and the docs pages'
examples, run as doctests.

The modules are imported by their installed names (``routekit.segment.crf``, ...), so the examples run the same
code a user imports.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil
from pathlib import Path

import pytest

import routekit

ROOT = Path(__file__).resolve().parents[1]
MODULES = sorted(
    ["routekit"]
    + [m.name for m in pkgutil.walk_packages(routekit.__path__, "routekit.") if not m.name.endswith("__main__")]
)


@pytest.mark.parametrize("name", MODULES)
def test_module_doctests(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} doctest examples failed in {name}"


def test_doctests_are_collected():
    """The walk finds the sub-packages' modules (a packaging mistake would leave it with only the root)."""
    assert {"routekit.segment.crf", "routekit.backend.decoding", "routekit.follow"} <= set(MODULES)


def test_readme_python_section():
    """The README's Python section runs as written (against the installed package and its embedded corpus)."""
    result = doctest.testfile(
        str(ROOT / "README.md"), module_relative=False, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    )
    assert result.attempted >= 25, "the README lost its Python examples"
    assert result.failed == 0, f"{result.failed} of {result.attempted} README examples failed"


DOCS_WITH_EXAMPLES = sorted(p for p in (ROOT / "docs").glob("*.md") if ">>> " in p.read_text(encoding="utf-8"))


def test_docs_pages_with_examples_are_found():
    """The examples moved out of the README (bring your own CRF, docs/decoding.md) are still run."""
    assert ROOT / "docs" / "decoding.md" in DOCS_WITH_EXAMPLES


@pytest.mark.parametrize("page", DOCS_WITH_EXAMPLES, ids=lambda p: p.name)
def test_docs_examples(page):
    result = doctest.testfile(
        str(page), module_relative=False, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    )
    assert result.attempted >= 10, f"{page.name} lost its Python examples"
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {page.name} failed"
