"""The commands' errors, shared by `smcarm.cli` and the subcommand modules it registers
(`smcarm.task.cli`, ...), which therefore need not import `smcarm.cli`."""


class UsageError(Exception):
    """A command line that cannot be run: one line, exit status 2."""
