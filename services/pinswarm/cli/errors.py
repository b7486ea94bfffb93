"""CLI error type: bad input, reported with the field it concerns and exit code 2."""


class UsageError(Exception):
    pass
