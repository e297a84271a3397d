"""What every layer shares: the config schema and YAML loader, the errors, the clock and the value types.

This is the bottom of the project: nothing in core/ imports robot/, drivers/,
vision/, behaviours/ or fakes/, so any of them may import it (see
docs/design.md, Layers).
"""
