"""Seed 004's active-marker robot detector: LED strips in HSV, blob tracks, chain-code patterns, persistence, pose.

Pure numpy/OpenCV: frames in, robot sightings out. The stages follow the
seed's Figure 7: `strips` (colour filter and blob shape), `tracks` (a Kalman
track per blob), `model` (a marker's model patterns as chain codes and
colours), `geometry` (pair and group likelihoods), `patterns` (groups of
eligible blobs matched against the models), `detector` (persistence and the
choice of one blob group per robot) and `pose` (ground-plane position and
heading from a calibrated camera).
"""
