"""Built-in system plugins: planar, torsional and two-link pendulums."""
