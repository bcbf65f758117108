"""Image sampling settings, MaterialX <-> Blender: the forward tables and their inverses, derived from them.

Import reads ``EXTENSIONS`` (an image's u/v address mode -> the Image Texture's extension) and
``INTERPOLATIONS`` (filtertype -> interpolation); export reads the inverses, ``ADDRESS_MODES`` and
``FILTERTYPES``. Blender's Smart interpolation (cubic when magnifying in Cycles) has no MaterialX name of its
own and exports as cubic: the one entry an inverse adds.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

# MaterialX uaddressmode / vaddressmode -> Blender Image Texture extension
EXTENSIONS: Mapping[str, str] = MappingProxyType(
    {"periodic": "REPEAT", "clamp": "EXTEND", "constant": "CLIP", "mirror": "MIRROR"})
# MaterialX filtertype -> Blender Image Texture interpolation
INTERPOLATIONS: Mapping[str, str] = MappingProxyType({"closest": "Closest", "linear": "Linear", "cubic": "Cubic"})

# Blender extension -> MaterialX address mode; Blender interpolation -> MaterialX filtertype
ADDRESS_MODES: Mapping[str, str] = MappingProxyType({bl: mx for mx, bl in EXTENSIONS.items()})
FILTERTYPES: Mapping[str, str] = MappingProxyType({**{bl: mx for mx, bl in INTERPOLATIONS.items()},
                                                   "Smart": "cubic"})
DEFAULT_ADDRESS_MODE = "periodic"  # the nodedef default, and Blender's REPEAT
DEFAULT_FILTERTYPE = "linear"


def address_mode(extension: str) -> str:
    """The MaterialX address mode for a Blender extension (an unknown one reads as the default)."""
    return ADDRESS_MODES.get(extension, DEFAULT_ADDRESS_MODE)


def filtertype(interpolation: str) -> str:
    """The MaterialX filtertype for a Blender interpolation (an unknown one reads as the default)."""
    return FILTERTYPES.get(interpolation, DEFAULT_FILTERTYPE)
