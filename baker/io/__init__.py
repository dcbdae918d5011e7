"""Files in and out: meshes, USD, textures, the write stage and atomic files."""
