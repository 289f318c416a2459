"""Each sub-command's ``--help`` shows the options it uses and no other (issue 35, item 5).

For every sub-command the test reads its handler's source (and that of every function the handler hands its
``args`` to, in any module) with :mod:`ast`, collects the ``args.NAME`` it reads, and checks that the sub-command's
parser offers exactly those: an option the handler reads must be there (or the command fails with an
AttributeError), an option it never reads must not (``--help`` would promise something the command ignores).
The framework's own options are allowed where the framework reads them: ``--debug`` on the top-level parser, and
``--scheduler`` wherever ``--jobs`` is read (:func:`routekit.segment.plumbing.cli.add_jobs_options` adds both;
the framework's scheduler context reads ``--scheduler``). ``getattr(args, NAME, default)`` reads are optional.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import inspect
import textwrap

import pytest

from routekit.segment.plumbing.cli import build_parser, main

UNREACHABLE = {
    # sub-command: {attribute: why the handler never reads it, although a helper it calls has a branch that does}
    "policy show": {
        "stata_expert": "show draws a Stata floor's rollout from the policy file's own expert (_policy_expert); "
        "_training's Stata branch, which reads --stata-expert, runs only for office and SAIL here, where it is "
        "never taken"
    }
}
"""Reads the static walk finds on a path the sub-command cannot take: its parser must not offer them."""


def leaves() -> dict[str, argparse.ArgumentParser]:
    """Every sub-command's parser, by its words (``"policy decode"``)."""
    found = {}

    def walk(parser, words):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, child in action.choices.items():
                    walk(child, [*words, name])
        if parser.get_default("func") is not None:
            found[" ".join(words)] = parser

    walk(build_parser(), [])
    return found


def _function_node(func) -> ast.FunctionDef:
    tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    node = tree.body[0]
    assert isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)), func
    return node


def _resolve(name: str, func, node: ast.FunctionDef):
    """The function ``name`` means inside ``func``: a global of its module, or a name the function imports."""
    if name in func.__globals__:
        return func.__globals__[name]
    for imp in ast.walk(node):
        if isinstance(imp, ast.ImportFrom):
            for alias in imp.names:
                if (alias.asname or alias.name) == name:
                    module = importlib.import_module(
                        "." * imp.level + (imp.module or ""), func.__module__.rpartition(".")[0]
                    )
                    return getattr(module, alias.name)
    raise AssertionError(f"{func.__qualname__} hands args to {name}, which the test cannot find")


def args_read(func, param: str = "args", seen=None) -> tuple[set[str], set[str]]:
    """``(required, optional)``: the attributes of ``param`` that ``func`` and every function it hands ``param`` to
    read (``optional``: through ``getattr`` with a default, or ``hasattr``)."""
    seen = set() if seen is None else seen
    if (func, param) in seen:
        return set(), set()
    seen.add((func, param))
    node = _function_node(func)
    required, optional = set(), set()

    def is_param(expr) -> bool:
        return isinstance(expr, ast.Name) and expr.id == param

    for sub in ast.walk(node):
        if isinstance(sub, ast.Attribute) and is_param(sub.value) and isinstance(sub.ctx, ast.Load):
            required.add(sub.attr)
        if not isinstance(sub, ast.Call):
            continue
        if (
            isinstance(sub.func, ast.Name)
            and sub.func.id in ("getattr", "hasattr")
            and sub.args
            and is_param(sub.args[0])
        ):
            name = sub.args[1].value
            (required if sub.func.id == "getattr" and len(sub.args) == 2 else optional).add(name)
            continue
        handed = [k for k, a in enumerate(sub.args) if is_param(a)]
        by_name = [kw.arg for kw in sub.keywords if is_param(kw.value)]
        if not handed and not by_name:
            continue
        assert isinstance(sub.func, ast.Name), f"{func.__qualname__} hands args to {ast.unparse(sub.func)}"
        callee = _resolve(sub.func.id, func, node)
        params = list(inspect.signature(callee).parameters)
        for name in [params[k] for k in handed] + by_name:
            r, o = args_read(callee, name, seen)
            required |= r
            optional |= o
    return required, optional


def offered(parser: argparse.ArgumentParser) -> set[str]:
    return {a.dest for a in parser._actions if not isinstance(a, argparse._HelpAction)}


def test_the_walk_follows_the_helpers():
    """``policy train`` reads --rounds only through _trainer_params, and --data through _floor_dir."""
    required, optional = args_read(leaves()["policy train"].get_default("func"))
    assert {"rounds", "epochs", "data", "stata_expert", "task", "quiet"} <= required
    assert "learner" in optional
    required, _ = args_read(leaves()["segment train"].get_default("func"))
    assert {"template", "c1", "max_iterations", "output", "corpus"} <= required  # crf_params_from_args, imported


@pytest.mark.parametrize("command", sorted(leaves()))
def test_each_sub_command_offers_exactly_the_options_it_reads(command):
    parser = leaves()[command]
    required, optional = args_read(parser.get_default("func"))
    never = UNREACHABLE.get(command, {})
    required -= set(never)
    framework = {"scheduler"} if "jobs" in required else set()
    has = offered(parser)
    missing = sorted(required - has - set(parser._defaults))
    assert missing == [], f"`routekit {command}` reads options its parser lacks: {missing}"
    unused = sorted(has - required - optional - framework)
    assert unused == [], f"`routekit {command} --help` offers options the command never reads: {unused}"


def test_policy_decode_help_shows_only_decode_options(capsys):
    with pytest.raises(SystemExit):
        main(["policy", "decode", "--help"])
    out = capsys.readouterr().out
    for option in ("--rounds", "--epochs", "--task", "--stata-expert", "--learner", "--train-limit", "--jobs"):
        assert option not in out, option
    for option in ("--env", "--data", "--model", "--text", "--start", "--heading", "--direction", "--sdcs", "--json"):
        assert option in out, option
