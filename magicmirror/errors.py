"""Errors that carry a message meant for the user (CLI exit 2, HTTP 4xx)."""


class MagicMirrorError(Exception):
    """Base class for errors the user can act on."""


class InputError(MagicMirrorError):
    """The user's input is unusable: the message says which input and why."""


class ModelFilesMissing(MagicMirrorError):
    """Third-party model files are not in the cache (run `make models`)."""
