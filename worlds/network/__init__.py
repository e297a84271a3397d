"""The camera network's shipped building (package data, core/paths.py)."""
