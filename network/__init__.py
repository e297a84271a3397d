"""Seed 004's self-organising camera network: camera agents that learn their neighbours, plan routes, guide robots.

A top-level package beside robot/ (it uses vision/ and, in simulation,
fakes/; robot/ only starts it). The agents are sans-I/O cores (`agent`,
`robot_agent`): messages and frames in, messages out; `bus` carries messages
in one process (tests, benchmark) and `zenoh_bus` between processes over
Zenoh (peers on loopback by default, a router for a real deployment).
"""
