"""Re-export the bundled-mesh generators (scripts/make_meshes.py) for tests."""

import importlib.util
import os

_path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scripts",
                     "make_meshes.py")
_spec = importlib.util.spec_from_file_location("make_meshes", _path)
_mod = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_mod)
plane, sphere, torus, grid_faces = _mod.plane, _mod.sphere, _mod.torus, _mod.grid_faces
