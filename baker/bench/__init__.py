"""`bake bench`: run time against error, and the comparison with Blender."""
