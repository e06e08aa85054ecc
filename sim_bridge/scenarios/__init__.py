"""Shipped scenario files (a package only so that the wheel carries the YAML files)."""
