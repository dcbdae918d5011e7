"""UV atlases: keep the file's UVs or chart (xatlas in worker processes) and pack."""
