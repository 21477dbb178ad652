"""The one error every data source raises: a message to show the user as is."""

from __future__ import annotations


class DataError(RuntimeError):
    """A read or an action that failed; ``str()`` is a message to show the user as is."""
