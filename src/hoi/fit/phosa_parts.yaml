# PHOSA's hand-made interaction pairs (body part, object contact region) per category: the commonsense prior the
# PHOSA baseline's fine interaction loss pulls together when the two parts are closer than fit.fine_threshold.
# Body parts: hoi.body.PART_RULES; object regions: contact_regions of src/hoi/objects/categories/<category>.yaml.
barbell: [[left_hand, grip_left], [right_hand, grip_right], [left_hand, grip_right], [right_hand, grip_left]]
baseball_bat: [[left_hand, handle], [right_hand, handle]]
basketball: [[left_hand, surface], [right_hand, surface]]
bicycle: [[left_hand, grip_left], [right_hand, grip_right], [butt, saddle], [left_foot, pedal_left],
          [right_foot, pedal_right]]
cello: [[left_hand, neck], [right_hand, bow_region], [front, chest]]
skateboard: [[left_foot, deck_top], [right_foot, deck_top]]
tennis_racket: [[right_hand, handle], [left_hand, handle]]
violin: [[left_hand, neck], [neck, chin_rest], [left_shoulder, shoulder]]
