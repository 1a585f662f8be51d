"""Evaluation against ground truth: detections, ground segmentation, planners against baselines."""
