"""The bag subsystem's I/O errors: one type per kind of failure, each a one-line message.

Misuse (a bad argument) raises ValueError/TypeError instead.
"""
from __future__ import annotations


class BagError(Exception):
    """A bag could not be written or read; the message is one line naming the file."""


class BagExistsError(BagError):
    """The output bag already exists: a bag is never overwritten."""


class DiskFullError(BagError):
    """The disk (or quota) is full. What was flushed before stays in the file."""


class BagFormatError(BagError):
    """The file is not a readable MCAP bag (or not a complete one: see ``recover``)."""
