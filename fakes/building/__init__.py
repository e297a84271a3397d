"""Seed 004's simulated building: corridors and rooms, ceiling cameras, robots carrying LED markers, people, faults."""
