"""Build hooks: the few things a declarative recipe can't say, such as loading an image datablock."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

_HOOKS: dict[str, Callable[[Any, Any, list[str]], None]] = {}


def hook(name: str) -> Callable:
    def register(fn: Callable) -> Callable:
        _HOOKS[name] = fn
        return fn

    return register


def run(name: str, node: Any, plan_node: Any, warnings: list[str]) -> None:
    fn = _HOOKS.get(name)
    if fn is None:
        raise KeyError(f"unknown build hook '{name}'")
    fn(node, plan_node, warnings)
