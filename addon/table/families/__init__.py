"""Mapping families: each module registers the Entries for one group of MaterialX categories."""

import importlib

FAMILIES = ("math", "math_more", "color", "color_more", "geometry", "texture", "hextile", "noise", "flake", "shading",
            "matrix")


def load_all() -> None:
    for name in FAMILIES:
        importlib.import_module(f"{__name__}.{name}").register_family()
