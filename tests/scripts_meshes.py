"""The bundled-mesh generators (baker/samples.py), re-exported for tests."""

from baker.samples import grid_faces, plane, sphere, torus

__all__ = ["grid_faces", "plane", "sphere", "torus"]
