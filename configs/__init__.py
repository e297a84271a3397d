"""The shipped platform configs (package data): the default robot and what `robot init` starts from.

Found with `importlib.resources.files("configs")` (core/paths.py), so they
are there in an installed copy as in the checkout.
"""
