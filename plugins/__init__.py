"""phbench's built-in plugins, registered through the ``phbench`` entry-point group."""
