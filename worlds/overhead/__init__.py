"""The overhead testbed's shipped worlds (package data, core/paths.py)."""
