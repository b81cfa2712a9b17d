"""Object 6D pose from an image: part-labelled clicks solved to a pose (:mod:`hoi.objpose.clicks`), and a
CDPN-style model that predicts a correspondence map, a pose, a confidence score and part-outline clicks from
what a user's frame has (:mod:`hoi.objpose.model`, :mod:`hoi.objpose.train`, :mod:`hoi.objpose.predict`)."""
