"""Fuzz harnesses of the scenario and trajectory loaders (see fuzz/README.md)."""
