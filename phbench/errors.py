"""Errors that phbench reports to the user as one line, without a traceback."""


class PhbenchError(Exception):
    """A user-facing error: bad input, an unknown plugin name, a missing file.

    The command line prints ``error: <message>`` and exits with status 2.
    """


class PluginError(PhbenchError):
    """A plugin is unknown, duplicated or does not satisfy its contract."""
