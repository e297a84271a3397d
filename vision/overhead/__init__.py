"""Seed 003: an overhead tracker for a fleet of identical small cars (pure numpy/OpenCV, no I/O).

detect: threshold, morphology, car-shaped blobs, superblob splitting.
orientation: static orientation from the windscreen, heading from motion.
fleet: one MOSSE + constant-velocity Kalman track per car, optimal assignment.
correlation: the MOSSE filter (on OpenCV's DFT); motion: the Kalman filter.
calibrate: the image -> table homography (chessboard or four corners).
report: the per-car record the stream and the CSV carry.
"""
