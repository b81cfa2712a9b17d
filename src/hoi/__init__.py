"""hoi: monocular human-object reconstruction with a 3D spatial-relation prior learned from 2D images.

Implements Huo, Shi, Wang, "Monocular Human-Object Reconstruction in the Wild" (ACM MM 2024, WildHOI).
Subpackages by concern: ``geometry``, ``body``, ``objects``, ``render`` (and the pipeline stages built on them).
"""

__version__ = "0.1.0"
