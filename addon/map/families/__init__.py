"""Mapping families: each module registers the Entries for one group of MaterialX categories."""

import importlib

FAMILIES = ("math", "color", "vector", "geometry", "texture", "shading")


def load_all() -> None:
    for name in FAMILIES:
        try:
            module = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            continue
        module.register_family()
