"""mtlx_core: read, resolve, validate, evaluate, flatten and write MaterialX documents, nested graphs included.

Pure Python on lxml. This package never imports bpy; the Blender glue lives in ``addon/``.

Data flows ``read -> resolve -> (validate | evaluate | flatten) -> write``; each step is one module.
"""

from .errors import Issue, MtlxError, MtlxEvalError, MtlxIncludeError, MtlxParseError, MtlxReferenceError, Severity
from .model import Comment, Document, Element, Implementation, Include, Input, Node, NodeDef, NodeGraph, Output
from .read import read_file, read_string
from .write import to_string, write_file

__all__ = [
    "Comment", "Document", "Element", "Implementation", "Include", "Input", "Issue", "MtlxError", "MtlxEvalError",
    "MtlxIncludeError", "MtlxParseError", "MtlxReferenceError", "Node", "NodeDef", "NodeGraph", "Output", "Severity",
    "read_file", "read_string", "to_string", "write_file",
]
__version__ = "0.1.0"
