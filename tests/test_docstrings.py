"""Every public callable documents its parameters, parsed as numpydoc, against its signature.

The walk covers every name in the ``__all__`` of every public module of the package (the
package, its sub-packages and their modules whose names do not start with an underscore):
functions, classes (the class docstring's ``Parameters`` against the constructor's
signature; a dataclass's fields may be documented as ``Parameters`` or ``Attributes``, a
field inherited from a dataclass of the package in the docstring of the base that declares
it), and the public methods and properties of those classes.

A parameter is documented when its name appears in ``Parameters`` or ``Other Parameters``
(``*args`` / ``**kwargs`` are only checked when documented, then as such; a parameter whose
name starts with an underscore is private and not checked); a documented name must be in
the signature. Every public function also carries a runnable example. The parser is
``numpydoc.docscrape``, so an entry counts only where numpydoc reads one: a name in prose
does not.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import re
import warnings

import pytest
from numpydoc.docscrape import NumpyDocString

import suspopt

# Methods that must carry a runnable example besides every public function (below).
NEED_EXAMPLES = ("suspopt.mpc.nonlinear.NonlinearMPC.plan",)


def _public_modules():
    """Every module of the package whose dotted name has no component starting with ``_``."""
    names = ["suspopt"]
    for info in pkgutil.walk_packages(suspopt.__path__, "suspopt."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return [importlib.import_module(name) for name in sorted(names)]


def _qualname(obj) -> str:
    return f"{obj.__module__}.{obj.__qualname__}"


def _own(obj) -> bool:
    return getattr(obj, "__module__", "").split(".")[0] == "suspopt"


def _collect():
    """``(qualified name, object, kind)`` for every public callable, each once."""
    seen: dict[int, tuple[str, object, str]] = {}

    def add(obj, kind):
        if id(obj) not in seen:
            seen[id(obj)] = (_qualname(obj), obj, kind)

    for module in _public_modules():
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if inspect.ismodule(obj) or not _own(obj):
                continue
            if inspect.isclass(obj):
                add(obj, "class")
                for attr in dir(obj):
                    if attr.startswith("_"):
                        continue
                    static = inspect.getattr_static(obj, attr)
                    if isinstance(static, property):
                        if static.fget is not None and _own(static.fget):
                            add(static.fget, "property")
                        continue
                    if isinstance(static, (staticmethod, classmethod)):
                        static = static.__func__
                    if _cached_property(static):
                        add(static.func, "property")
                    elif inspect.isfunction(static) and _own(static):
                        add(static, "method")
            elif inspect.isfunction(obj):
                add(obj, "function")
    return sorted(seen.values(), key=lambda item: item[0])


def _cached_property(obj) -> bool:
    import functools

    return isinstance(obj, functools.cached_property) and _own(obj.func)


CALLABLES = _collect()


def _parse(obj) -> NumpyDocString:
    doc = inspect.getdoc(obj)
    assert doc, f"{_qualname(obj)}: no docstring"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            return NumpyDocString(doc)
        except (ValueError, UserWarning) as err:  # unknown or repeated section, bad layout
            pytest.fail(f"{_qualname(obj)}: numpydoc cannot parse the docstring: {err}")


def _names(entries) -> list[str]:
    """The names of a numpydoc parameter list (``x, y : float`` documents both)."""
    out = []
    for entry in entries:
        for name in entry.name.split(","):
            name = name.strip().replace("\\", "")
            if name:
                out.append(name)
    return out


def _signature_names(sig: inspect.Signature) -> tuple[list[str], dict[str, str]]:
    """Named parameters that must be documented, and the variadic ones by bare name."""
    named, variadic = [], {}
    for i, param in enumerate(sig.parameters.values()):
        if (i == 0 and param.name in ("self", "cls")) or param.name.startswith("_"):
            continue  # the bound instance; a private keyword is not API
        if param.kind is param.VAR_POSITIONAL:
            variadic[param.name] = "*" + param.name
        elif param.kind is param.VAR_KEYWORD:
            variadic[param.name] = "**" + param.name
        else:
            named.append(param.name)
    return named, variadic


def _check_parameters(where: str, sig: inspect.Signature, documented: list[str], extra=()):
    """Every named parameter documented; every documented name a parameter of ``sig``."""
    named, variadic = _signature_names(sig)
    problems = []
    for name in named:
        if name not in documented and name not in extra:
            problems.append(f"parameter {name!r} is not documented")
    for name in documented:
        bare = name.lstrip("*")
        if bare in named:
            continue
        if bare in variadic:
            if name != variadic[bare]:
                problems.append(f"{name!r} is documented, the signature has {variadic[bare]!r}")
            continue
        problems.append(f"{name!r} is documented but not a parameter of {sig}")
    assert not problems, f"{where}: " + "; ".join(problems)


def test_the_walk_finds_the_public_api():
    """The walk sees the entry points from every sub-package (an empty walk would pass)."""
    names = {qual for qual, _, _ in CALLABLES}
    for expected in (
        "suspopt.simulate.simulate",
        "suspopt.models.core.Model",
        "suspopt.models.core.Model.linearize",
        "suspopt.linear.statespace.StateSpace.freqresp",
        "suspopt.road.profile.RoadProfile",
        "suspopt.design.problem.DesignProblem.evaluate",
        "suspopt.control.plant.Plant",
        "suspopt.mpc.controller.SemiActiveMPC",
        "suspopt.hysteresis.identify.identify_bouc_wen",
        "suspopt.plotting.plot_loop",
    ):
        assert expected in names, expected
    assert len(CALLABLES) > 200


@pytest.mark.parametrize(
    ("qualname", "obj", "kind"), CALLABLES, ids=[qual for qual, _, _ in CALLABLES]
)
def test_docstring_documents_the_signature(qualname, obj, kind):
    doc = _parse(obj)
    documented = _names(doc["Parameters"]) + _names(doc["Other Parameters"])
    if kind == "property":
        assert not documented, f"{qualname}: a property takes no parameters, yet {documented}"
        return
    if kind != "class":
        _check_parameters(qualname, inspect.signature(obj), documented)
        return
    attributes = _names(doc["Attributes"])
    fields = dataclasses.fields(obj) if dataclasses.is_dataclass(obj) else ()
    field_names = {f.name for f in fields}
    inherited = [f.name for f in fields if _documented_by_base(obj, f.name)]
    # A dataclass's constructor parameters are its fields: documented as either section
    # (an inherited one where its base declares it).
    _check_parameters(
        qualname,
        _constructor_signature(obj),
        documented,
        extra=[name for name in attributes if name in field_names] + inherited,
    )
    for f in fields:
        if not f.name.startswith("_"):
            assert f.name in documented or f.name in attributes or f.name in inherited, (
                f"{qualname}: field {f.name!r} is documented neither in Parameters "
                "nor in Attributes (nor by the base of the package that declares it)"
            )
    for name in attributes:
        assert name in field_names or hasattr(obj, name) or _assigned(obj, name), (
            f"{qualname}: attribute {name!r} is documented but the class has no such "
            "field, property, class attribute or attribute set on its instances"
        )


def _documented_by_base(cls, name: str) -> bool:
    """Whether the field ``name`` of ``cls`` is declared by a base of the package that documents it.

    The base is the first class of the MRO whose own annotations declare the field (a
    subclass that declares it again owns it); it documents it in its docstring's
    ``Parameters`` or ``Attributes``, parsed as numpydoc.
    """
    owner = next((b for b in cls.__mro__ if name in vars(b).get("__annotations__", {})), None)
    if owner is None or owner is cls or not _own(owner):
        return False
    doc = _parse(owner)
    return name in _names(doc["Parameters"]) + _names(doc["Attributes"])


def _constructor_signature(cls) -> inspect.Signature:
    """The signature of ``cls(...)``; a builtin constructor (an exception's) takes ``*args``.

    A constructor inherited unchanged from outside the package (``argparse.ArgumentParser``)
    takes ``*args, **kwargs``: its parameters are its owner's, and change with its version.
    """
    own = [base for base in cls.__mro__ if _own(base)]
    if not any("__init__" in vars(b) or "__new__" in vars(b) for b in own):
        outside = [b for b in cls.__mro__ if not _own(b) and b is not object]
        if outside and any("__init__" in vars(b) for b in outside):
            return inspect.Signature(
                [
                    inspect.Parameter("args", inspect.Parameter.VAR_POSITIONAL),
                    inspect.Parameter("kwargs", inspect.Parameter.VAR_KEYWORD),
                ]
            )
    try:
        return inspect.signature(cls)
    except ValueError:
        own = [base for base in cls.__mro__ if _own(base)]
        assert not any("__init__" in vars(b) or "__new__" in vars(b) for b in own), cls
        args = inspect.Parameter("args", inspect.Parameter.VAR_POSITIONAL)
        return inspect.Signature([args])


def _assigned(cls, name: str) -> bool:
    """Whether the class (or a base of the package) sets ``name`` on its instances."""
    pattern = re.compile(
        rf"\bself\.{name}\s*(:[^=\n]+)?=[^=]|object\.__setattr__\(self, \"{name}\""
    )
    return any(pattern.search(inspect.getsource(base)) for base in cls.__mro__ if _own(base))


# The command line's own modules (suspopt.cli.<command>, suspopt.cli.config.*) are checked for
# their parameters like any other, but their examples are the command lines of the CLI
# docstring and tests/test_cli*.py, which run every sub-command.
_CLI_INSIDE = re.compile(r"^suspopt\.cli\.")

EXAMPLES = [
    (qual, obj)
    for qual, obj, kind in CALLABLES
    if kind == "function" and not _CLI_INSIDE.match(qual)
] + [(qual, obj) for qual, obj, _ in CALLABLES if qual in NEED_EXAMPLES]


@pytest.mark.parametrize(("qualname", "obj"), EXAMPLES, ids=[qual for qual, _ in EXAMPLES])
def test_public_functions_have_runnable_examples(qualname, obj):
    """An ``Examples`` section with a ``>>>`` line (``--doctest-modules`` runs it)."""
    doc = _parse(obj)
    assert re.search(r"^>>> ", "\n".join(doc["Examples"]), re.M), f"{qualname}: no example"


def test_examples_cover_the_entry_points():
    names = {qual for qual, _ in EXAMPLES}
    assert set(NEED_EXAMPLES) <= names, set(NEED_EXAMPLES) - names
    assert "suspopt.simulate.simulate" in names and "suspopt.road.iri.iri" in names
