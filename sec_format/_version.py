"""The toolkit's version (kept here so that ``sec --version`` imports nothing else)."""

__version__ = "0.2.0"
