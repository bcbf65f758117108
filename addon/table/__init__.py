"""table: the declarative MaterialX <-> Blender node table, read forwards by import and backwards by export.

Pure Python (no bpy, enforced by ruff's TID251): recipes, socket types, colour spaces, surface conversions and
one module per family of MaterialX categories (``families/``).
"""
