name: basketball
description: Size-7 basketball (diameter 24 cm).
canonical_frame: centre of the ball at the origin; any axes (full rotational symmetry).
typical_size: 0.24
primitives:
  - type: sphere
    part: ball
    radius: 0.12
    subdivisions: 3
keypoints:
  - name: center
    select: {parts: [ball]}
contact_regions:
  surface: {parts: [ball]}
symmetry:
  type: spherical
