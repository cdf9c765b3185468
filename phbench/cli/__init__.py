"""The ``phbench`` command line."""
