"""Seed 003's testbed, simulated: an overhead camera over a projected table with a fleet of micro cars."""
