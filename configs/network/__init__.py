"""The camera network's shipped config and Zenoh security sample (package data)."""
