# The phbench contract kit: one test per check and case over this package's plugins
# (test_power_balance[duffing-jax], test_closed_loop[duffing-oes-jax], ...).
pytest_plugins = ["phbench.testing.plugin"]
