"""Command-line interface: ``reactive-stepping``."""
