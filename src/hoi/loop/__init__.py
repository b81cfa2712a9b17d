"""The human-in-the-loop object annotation stage (paper, "Human-Object Keypoint Annotations"): a few frames
clicked, a pose model trained on them, its frames reviewed, the wrong ones clicked, and again."""
