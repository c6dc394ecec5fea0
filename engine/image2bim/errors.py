"""Typed errors that the CLI and the service turn into one clear line and a non-zero exit."""


class Image2BimError(Exception):
    """Base of every error the engine raises on purpose."""

    exit_code = 1


class InputError(Image2BimError):
    """Bad input from the user: names the file and what is wrong with it."""

    exit_code = 2


class StageError(Image2BimError):
    """A pipeline stage could not produce its output, e.g. ``poses: only 3 of 56 images registered``."""

    exit_code = 1

    def __init__(self, stage, message):
        self.stage = stage
        super().__init__(f"{stage}: {message}")


class Cancelled(Image2BimError):
    """The job was cancelled between two units of work (nothing half-written is left)."""

    exit_code = 130
