"""build: turn a map.plan.ImportPlan into Blender data (node groups, materials). The only bpy-heavy step."""
