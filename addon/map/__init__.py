"""map: the declarative MaterialX <-> Blender node table, shared by import and export. Pure Python (no bpy)."""
