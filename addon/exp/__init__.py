"""exp: the export direction, gather -> natives -> unmap -> write.

``gather`` reads Blender trees into plain records (``records``); everything after it is pure Python and reads
the same table as import, backwards. ``pipeline`` runs the steps with one ExportContext; ``publish`` uses the
same passes to write a definition.
"""
