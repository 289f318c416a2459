"""Every docstring example of the installed ``routekit`` modules, and the README's Python section, run as doctests.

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
MODULES = sorted(["routekit"] + [m.name for m in pkgutil.walk_packages(routekit.__path__, "routekit.")
                                 if not m.name.endswith("__main__")])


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
    result = doctest.testfile(str(ROOT / "README.md"), module_relative=False,
                              optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 25, "the README lost its Python examples"
    assert result.failed == 0, f"{result.failed} of {result.attempted} README examples failed"
