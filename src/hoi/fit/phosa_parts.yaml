# PHOSA's hand-made interaction pairs (body part, object contact region) per category: the commonsense prior the
# PHOSA baseline's fine interaction loss pulls together when the two parts are closer than fit.fine_threshold.
# Body parts: hoi.body.PART_RULES; object regions: contact_regions of src/hoi/objects/categories/<category>.yaml.
#
# Sources. PHOSA's public code (facebookresearch/phosa, phosa/constants.py) publishes part pairs for one of these
# categories only, the bicycle: {"seat": ["butt"], "handle": ["lhand", "rhand"]}; the bicycle entry below is
# that (the handle as its two grips). The WildHOI authors' PHOSA baseline reads per-category part files
# (data/contact/*.json) that their release does not include, so the other entries are this project's, hand-made in
# PHOSA's spirit (the parts a person holds or stands on). The loss weights are those of the authors' PHOSA
# baseline (optimize_with_phosa.py: inter 1, inter_part 1, depth 0.01; config fit.methods.phosa). Unlike PHOSA's
# coarse term, which pulls the object towards named person parts (INTERACTION_MAPPING), ours pulls the whole
# body's centroid.
barbell: [[left_hand, grip_left], [right_hand, grip_right], [left_hand, grip_right], [right_hand, grip_left]]
baseball_bat: [[left_hand, handle], [right_hand, handle]]
basketball: [[left_hand, surface], [right_hand, surface]]
bicycle: [[butt, saddle], [left_hand, grip_left], [right_hand, grip_right]]
cello: [[left_hand, neck], [right_hand, bow_region], [front, chest]]
skateboard: [[left_foot, deck_top], [right_foot, deck_top]]
tennis_racket: [[right_hand, handle], [left_hand, handle]]
violin: [[left_hand, neck], [neck, chin_rest], [left_shoulder, shoulder]]
