"""The overhead tracker's shipped testbed config (package data)."""
