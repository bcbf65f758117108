"""Typed options for import and export, built from an operator or the command line (never a loose dict)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class ImportOptions:
    search_paths: tuple[str, ...] = ()  # extra MaterialX library folders (definitions, includes)
    texture_paths: tuple[str, ...] = ()  # extra folders to look for textures in
    strict: bool = False  # refuse not-quite-XML instead of reading it with a warning


@dataclass
class ImportReport:
    """What an import did; its fields are the headless report's contract."""

    file: str
    materials: list[str] = field(default_factory=list)
    node_groups: list[str] = field(default_factory=list)
    nodes: int = 0
    max_depth: int = 0
    unsupported: list[dict[str, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    source: str = ""  # the text datablock recording the source document (export starts from it)

    def as_dict(self) -> dict:
        return {
            "file": self.file, "source": self.source, "materials": self.materials, "node_groups": self.node_groups,
            "nodes": self.nodes, "max_depth": self.max_depth, "unsupported": self.unsupported,
            "warnings": self.warnings,
            "errors": self.errors,
        }
