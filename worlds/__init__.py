"""The shipped world files (package data), so an installed copy finds `default.yaml` and the scenarios.

Found with `importlib.resources.files("worlds")`; a world path in a config
that is not next to the config or in the current directory is looked up
here (core/paths.py, docs/readme/cli.md).
"""
