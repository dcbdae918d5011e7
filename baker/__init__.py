"""brick-baker: bake the lit brick shader of OpenGL Shading Language ch. 6
into UV-atlas textures with OpenCL.

    >>> import baker
    >>> result = baker.bake("meshes/torus.obj", "out/brick.exr", resolution=512)
    >>> result.color.shape          # (H, W, 4) float32, display RGB + coverage
"""

from .bake import BakeResult, bake
from .errors import BakeInputError, BakeInternalError
from .params import BakeParams, make_params
from .version import __version__

__all__ = ["bake", "BakeResult", "BakeParams", "make_params", "BakeInputError",
           "BakeInternalError", "__version__"]
