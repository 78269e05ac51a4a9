"""python/tumbler/_core.pyi describes the compiled module as it is: the same public names, the
same members of each class (a read-only property where the module has one, an attribute where
it can be set), and for every function and method the same parameters in the same order with
the same defaults. The signatures are read from the first line pybind11 writes into each
docstring and compared with the stub's syntax tree, so a binding added, renamed or given
another argument without its stub fails here."""

from __future__ import annotations

import ast
import inspect
import re
from pathlib import Path

import pytest

from tumbler import _core

STUB = Path(_core.__file__).with_name("_core.pyi")
if not STUB.exists():  # an installed copy without its stub: the one in the sources
    STUB = Path(__file__).resolve().parents[1] / "python" / "tumbler" / "_core.pyi"

NO_DEFAULT = object()


def split_top_level(text: str) -> list[str]:
    """``text`` split at the commas outside brackets and quotes."""
    parts, depth, quote, start = [], 0, "", 0
    for k, c in enumerate(text):
        if quote:
            quote = "" if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c in "([{":
            depth += 1
        elif c in ")]}":
            depth -= 1
        elif c == "," and depth == 0:
            parts.append(text[start:k].strip())
            start = k + 1
    tail = text[start:].strip()
    return [*parts, tail] if tail else parts


def runtime_parameters(function) -> list[tuple[str | None, object]]:
    """[(name, default or NO_DEFAULT)] from pybind11's signature line, without ``self``; the
    name None for a parameter bound without a name (pybind11 calls it arg0, arg1, ...: it can
    only be passed by position)."""
    doc = (function.__doc__ or "").strip()
    head = doc.split("\n", 1)[0]
    assert "(" in head and not head.startswith("Overloaded"), f"{function}: {head!r}"
    inner = head[head.index("(") + 1 : head.rindex(")")]
    params = []
    for part in split_top_level(inner):
        name, _, rest = part.partition(":")
        if name.strip() == "self":
            continue
        default = NO_DEFAULT
        pieces = split_top_level(rest.replace(" = ", ",= "))
        if len(pieces) > 1 and pieces[-1].startswith("= "):
            default = ast.literal_eval(pieces[-1][2:])
        name = name.strip()
        params.append((None if re.fullmatch(r"arg\d+", name) else name, default))
    return params


def stub_parameters(node: ast.FunctionDef) -> list[tuple[str | None, object]]:
    """As runtime_parameters, the name None for a positional-only parameter (before ``/``)."""
    args = node.args
    positional = [*args.posonlyargs, *args.args]
    defaults = [NO_DEFAULT] * (len(positional) - len(args.defaults))
    defaults += [ast.literal_eval(d) for d in args.defaults]
    only = {id(a) for a in args.posonlyargs}
    params = [
        (None if id(a) in only else a.arg, d)
        for a, d in zip(positional, defaults, strict=True)
        if a.arg != "self"
    ]
    kw = [
        (a.arg, NO_DEFAULT if d is None else ast.literal_eval(d))
        for a, d in zip(args.kwonlyargs, args.kw_defaults, strict=True)
    ]
    return params + kw


def stub_members(body: list[ast.stmt]) -> dict[str, tuple[str, object]]:
    """{name: (kind, detail)}: ("function" or "staticmethod", parameters), ("property", None:
    read-only), ("attribute", None), ("class", members)."""
    out: dict[str, tuple[str, object]] = {}
    for node in body:
        if isinstance(node, ast.ClassDef):
            out[node.name] = ("class", stub_members(node.body))
        elif isinstance(node, ast.FunctionDef):
            decorators = {d.id for d in node.decorator_list if isinstance(d, ast.Name)}
            if "property" in decorators:
                out[node.name] = ("property", None)
            elif "staticmethod" in decorators:
                out[node.name] = ("staticmethod", stub_parameters(node))
            else:
                out[node.name] = ("function", stub_parameters(node))
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = ("attribute", None)
    return out


def runtime_members(namespace: dict) -> dict[str, tuple[str, object]]:
    """As stub_members, for a namespace of the module (a class: its own members only)."""
    out: dict[str, tuple[str, object]] = {}
    for name, value in namespace.items():
        if name.startswith("_") and name != "__init__":
            continue
        if inspect.isclass(value):
            own = vars(value) if value.__module__ == _core.__name__ else {}
            out[name] = ("class", runtime_members(dict(own)))
        elif isinstance(value, staticmethod):
            out[name] = ("staticmethod", runtime_parameters(value.__func__))
        elif isinstance(value, property):
            out[name] = ("property" if value.fset is None else "attribute", None)
        elif callable(value):
            out[name] = ("function", runtime_parameters(value))
        else:
            out[name] = ("attribute", None)
    return out


STUBBED = stub_members(ast.parse(STUB.read_text()).body)
RUNTIME = runtime_members(vars(_core))


def test_the_stub_names_what_the_module_has():
    """The same public module-level names, each of the same kind."""
    assert set(RUNTIME) - set(STUBBED) == set(), "in the module, not in the stub"
    assert set(STUBBED) - set(RUNTIME) == set(), "in the stub, not in the module"
    for name in RUNTIME:
        assert STUBBED[name][0] == RUNTIME[name][0], name


@pytest.mark.parametrize("cls", sorted(n for n, (k, _) in RUNTIME.items() if k == "class"))
def test_each_class_has_the_stubs_members(cls):
    """Every method, property and attribute of the class, and only those; a property the
    module lets one set is an attribute in the stub, a read-only one an @property; and each
    method's parameters (names, order, defaults) are the stub's."""
    runtime, stubbed = RUNTIME[cls][1], STUBBED[cls][1]
    assert set(runtime) - set(stubbed) == set(), f"{cls}: in the module, not in the stub"
    assert set(stubbed) - set(runtime) == set(), f"{cls}: in the stub, not in the module"
    for name, (kind, detail) in runtime.items():
        assert stubbed[name][0] == kind, f"{cls}.{name}"
        if kind in ("function", "staticmethod"):
            assert stubbed[name][1] == detail, f"{cls}.{name}"


def test_each_function_has_the_stubs_parameters():
    functions = [n for n, (k, _) in RUNTIME.items() if k == "function"]
    assert len(functions) >= 6
    for name in functions:
        assert STUBBED[name][1] == RUNTIME[name][1], name


def test_the_comparison_sees_a_wrong_stub():
    """The parser reads a default, a renamed parameter and a missing member as differences."""
    wrong = ast.parse(
        "class Engine:\n    def step(self, n: int = 1) -> None: ...\n"
        "    @property\n    def dt(self) -> float: ...\n"
    ).body
    members = stub_members(wrong)["Engine"][1]
    assert members["step"] == ("function", [("n", 1)])
    assert members["step"][1] != RUNTIME["Engine"][1]["step"][1]  # n_steps, no default
    assert set(RUNTIME["Engine"][1]) - set(members)  # the stub lacks most members
    assert runtime_parameters(_core.Engine.__init__)[6] == ("skin", -1.0)
