"""User-facing errors: one clear line for the CLI, never a traceback."""


class UserError(Exception):
    """Bad input from the user (config, CLI, files). The CLI prints it as one line and exits 2."""

    exit_code = 2
