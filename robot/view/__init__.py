"""The live operator page (`robot run --view`): an aiohttp server in its own thread fed by a tick observer."""
