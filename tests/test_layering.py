"""routekit's layers (issue 35, item 3): every import between routekit modules goes down, never up or sideways.

From the bottom: the plumbing (``routekit.segment.plumbing.*``: errors, atomic writes, the disk cache, parallel
execution, the command-line framework) imports no other routekit module; ``segment`` imports only ``segment`` and
the plumbing; ``backend`` imports ``segment``, the plumbing and ``backend``; ``follow`` may import all of them (and the root
package, for ``routekit.__version__``). The root package ``routekit`` (``__init__.py``, ``__main__.py``) imports the command-line framework only: the
sub-commands reach it through the ``routekit.commands`` entry points, not through imports.

The walk is :mod:`test_import_cycles`'s: every module read with :mod:`ast`, imports at module level and inside
functions (a lazy import is still a dependency, only a later one), those under ``if TYPE_CHECKING:`` left out.

The same walk checks that only the command line raises its :class:`~routekit.segment.plumbing.errors.UsageError`:
the library raises :class:`~routekit.segment.plumbing.errors.ParameterError` for a value that cannot work.
"""

from __future__ import annotations

import ast
from pathlib import Path

from test_import_cycles import _imports, _modules

PLUMBING = "routekit.segment.plumbing"
LAYERS = ("plumbing", "segment", "backend", "follow")
"""From the bottom up: each layer may import its own and those below it."""

ROOT_MAY_IMPORT = {"routekit.segment.plumbing.cli"}
"""The root package runs the command line (``python -m routekit``) and imports nothing else of routekit."""


def layer(name: str) -> str:
    """The layer of a routekit module: ``root``, ``plumbing``, ``segment``, ``backend`` or ``follow``."""
    if name == PLUMBING or name.startswith(PLUMBING + "."):
        return "plumbing"
    parts = name.split(".")
    if len(parts) == 1 or parts[1] not in LAYERS:
        return "root"  # routekit, routekit.__main__
    return parts[1]


def allowed(importer: str, imported: str) -> bool:
    """Whether ``importer`` may import ``imported`` under the layering."""
    if layer(importer) == "root":
        return imported in ROOT_MAY_IMPORT
    if layer(imported) == "root":
        return layer(importer) == "follow"  # follow may import all: routekit.__version__, routekit.__file__
    return LAYERS.index(layer(imported)) <= LAYERS.index(layer(importer))


def layering_violations(modules: dict[str, Path]) -> list[str]:
    """``"importer -> imported"`` for every import among ``modules`` (name -> source file) the layering forbids."""
    names = set(modules)
    return sorted(
        f"{name} -> {target}"
        for name, path in modules.items()
        for target in _imports(name, path, names)
        if not allowed(name, target)
    )


def _raises_usage_error(node: ast.Raise) -> bool:
    exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
    return (isinstance(exc, ast.Name) and exc.id == "UsageError") or (
        isinstance(exc, ast.Attribute) and exc.attr == "UsageError"
    )


def usage_error_raises(modules: dict[str, Path]) -> list[str]:
    """``"module:LINE"`` of every ``raise UsageError`` (or ``raise errors.UsageError``) among ``modules``."""
    found = []
    for name, path in sorted(modules.items()):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        found += [f"{name}:{n.lineno}" for n in ast.walk(tree) if isinstance(n, ast.Raise) and _raises_usage_error(n)]
    return found


def usage_errors_outside_the_cli(modules: dict[str, Path]) -> list[str]:
    """:func:`usage_error_raises` in the modules that are not a ``cli.py``."""
    return usage_error_raises({name: path for name, path in modules.items() if path.name != "cli.py"})


def test_every_import_respects_the_layers():
    modules = _modules()
    assert {"routekit", "routekit.__main__", "routekit.segment.plumbing.cli", "routekit.follow.cli"} <= set(modules)
    assert layering_violations(modules) == []


def test_the_layers_are_what_the_walk_sees():
    names = ("routekit", "routekit.__main__", PLUMBING, PLUMBING + ".cli", "routekit.segment", "routekit.segment.cli")
    assert [layer(n) for n in names] == ["root", "root", "plumbing", "plumbing", "segment", "segment"]
    assert [layer(n) for n in ("routekit.backend.cli", "routekit.follow")] == ["backend", "follow"]
    modules = _modules()
    assert _imports("routekit.__main__", modules["routekit.__main__"], set(modules)) == {PLUMBING + ".cli"}


def test_only_the_command_line_raises_usage_errors():
    modules = _modules()
    assert usage_errors_outside_the_cli(modules) == []
    raising = {where.partition(":")[0] for where in usage_error_raises(modules)}
    assert {"routekit.backend.cli", "routekit.follow.cli"} <= raising  # the walk sees the cli modules' raises


def _package(tmp_path, files: dict[str, str]) -> dict[str, Path]:
    """A fake routekit written into ``tmp_path``: module name -> source, as the walk reads it."""
    modules = {}
    for name, source in files.items():
        path = tmp_path / (name.replace(".", "/") + ".py")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(source, encoding="utf-8")
        modules[name] = path
    return modules


def test_an_import_against_the_layers_is_reported(tmp_path):
    """A lazy import of backend in the plumbing, a relative import of backend in segment, the root importing
    segment and backend importing the root are each reported; an import under ``if TYPE_CHECKING:`` and imports
    down the layers are not."""
    modules = _package(
        tmp_path,
        {
            "routekit.__main__": "from routekit.segment.plumbing.cli import run\nfrom routekit.segment import crf\n",
            "routekit.segment.plumbing.cli": "def f():\n    from routekit.backend.maps import Map\n",
            "routekit.segment.plumbing.errors": "",
            "routekit.segment.crf": "from .plumbing.errors import E\nfrom ..backend import maps\n",
            "routekit.segment.cli": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from routekit.follow import x\n",
            "routekit.backend.maps": "from routekit.segment.crf import CrfChunker\n",
            "routekit.follow.x": "import routekit\nfrom routekit.backend.maps import Map\nfrom routekit.segment.plumbing.cli import main\n",
            "routekit.backend.sail": "def version():\n    import routekit\n",
            "routekit": "",
        },
    )
    assert layering_violations(modules) == [
        "routekit.__main__ -> routekit.segment.crf",
        "routekit.backend.sail -> routekit",
        "routekit.segment.crf -> routekit.backend.maps",
        "routekit.segment.plumbing.cli -> routekit.backend.maps",
    ]


def test_a_usage_error_raised_by_the_library_is_reported(tmp_path):
    modules = _package(
        tmp_path,
        {
            "routekit.segment.crf": "def fit(c1):\n    if c1 < 0:\n        raise UsageError('c1 < 0')\n",
            "routekit.backend.sail": "from routekit.segment.plumbing import errors\n\n\ndef f():\n    raise errors.UsageError\n",
            "routekit.follow.cli": "def _cmd(args):\n    raise UsageError('give --data')\n",
        },
    )
    assert usage_errors_outside_the_cli(modules) == ["routekit.backend.sail:5", "routekit.segment.crf:3"]
