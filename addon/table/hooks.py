"""The build-hook registry: what a declarative recipe can't say is named here and done at build time.

A recipe names a hook (``Recipe.hook``); the function registered under that name runs once per built node,
after the recipe made it and set its socket values, before any link: ``fn(node, plan_node, warnings)``.
The registry is plain Python, so the table can name and register hooks without importing bpy; hook bodies
touch bpy only when they run (during a build).
"""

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
