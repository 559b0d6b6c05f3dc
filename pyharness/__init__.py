"""spanfx harness: drives the bit-accurate span engine model and its double reference.

Modules: native (the C library), design (design points), scene / mesh / geometry (the host
side up to the engine boundary), stream (the engine input stream), render (one frame through
model and reference), metrics, images, cli.
"""

__version__ = "0.1.0"
