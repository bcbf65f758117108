"""imp: the import direction, read -> resolve -> plan -> build.

``plan`` is pure Python (the document as trees of Blender nodes to make); ``builder``, ``hooks`` and
``layout`` make them with bpy; ``pipeline`` runs the steps with one ImportContext.
"""
