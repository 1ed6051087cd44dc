"""Every public function and method of the Python API has a numpy-style docstring.

A callable that takes arguments lists them under ``Parameters``; one that returns
something says what under ``Returns`` (or ``Yields``). A class's constructor is
documented in the class docstring, as numpydoc has it. The compiled ``sogm._core`` types
are checked the same way (their docstrings come from the bindings crate); their return
types are read from the stubs, so only their ``Parameters`` are checked here.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Iterator
from typing import Any

import pytest

import sogm

MODULES = (
    "sogm",
    "sogm.hmm",
    "sogm.supercell",
    "sogm.metrics",
    "sogm.sim",
    "sogm.path",
    "sogm.baselines",
    "sogm.plot",
    "sogm.experiment",
    "sogm.pretrained",
)


def _public_callables() -> Iterator[tuple[str, Callable[..., Any], Any]]:
    """``(qualified name, callable, owning class or None)`` of every public callable."""
    seen: set[int] = set()
    for name in MODULES:
        module = importlib.import_module(name)
        for attr in getattr(module, "__all__", ()):
            obj = getattr(module, attr)
            if inspect.ismodule(obj) or id(obj) in seen:
                continue
            seen.add(id(obj))
            if inspect.isclass(obj):
                if issubclass(obj, BaseException):
                    continue
                for cls in obj.__mro__:
                    if cls is object or not cls.__module__.startswith("sogm"):
                        continue
                    for member, value in vars(cls).items():
                        if member.startswith("_") or isinstance(value, property):
                            continue
                        if isinstance(value, (staticmethod, classmethod)):
                            value = value.__func__
                        if callable(value) and id(value) not in seen:
                            seen.add(id(value))
                            yield f"{name}.{attr}.{member}", value, obj
            elif callable(obj):
                yield f"{name}.{attr}", obj, None


def _arguments(func: Callable[..., Any]) -> list[str]:
    try:
        signature = inspect.signature(func)
    except (TypeError, ValueError):
        text = (inspect.getdoc(func) or "").split("\n", 1)[0]
        return [] if "()" in text else ["?"]
    return [p for p in signature.parameters if p not in ("self", "cls")]


def _returns_something(func: Callable[..., Any]) -> bool:
    if not inspect.isfunction(func):
        return False  # compiled: the stubs say what it returns (checked by stubtest)
    annotation = inspect.signature(func).return_annotation
    return annotation not in ("None", None, inspect.Signature.empty, "NoReturn")


CALLABLES = sorted(_public_callables(), key=lambda item: item[0])


def test_the_walk_finds_the_public_api() -> None:
    names = {name for name, _, _ in CALLABLES}
    assert {"sogm.GMMHMM.fit", "sogm.metrics.macro_f1", "sogm.SemanticGrid.fuse"} <= names
    assert len(names) > 80


@pytest.mark.parametrize(("name", "func", "owner"), CALLABLES, ids=[c[0] for c in CALLABLES])
def test_numpy_style_docstring(name: str, func: Callable[..., Any], owner: Any) -> None:
    doc = inspect.getdoc(func) or ""
    assert doc, f"{name} has no docstring"
    if _arguments(func):
        assert "Parameters\n----------" in doc, f"{name} takes arguments: list them"
    if _returns_something(func):
        assert "Returns\n-------" in doc or "Yields\n------" in doc, f"{name}: say what it returns"


def test_classes_document_their_constructor() -> None:
    for cls in (sogm.BakisHMM, sogm.GMMHMM, sogm.GaussianHMM, sogm.Supercells, sogm.SemanticGrid):
        doc = inspect.getdoc(cls) or ""
        assert "Parameters\n----------" in doc, cls.__name__
