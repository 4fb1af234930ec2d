"""Data package: the JSON Schemas of the SEC document and of the MCAP messages (read with importlib.resources)."""
