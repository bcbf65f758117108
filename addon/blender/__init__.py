"""blender: what Blender's UI sees: operators, the sidebar panel, preferences, drag and drop, the USD hook,
and the one module that knows how Blender versions differ (``compat``)."""
