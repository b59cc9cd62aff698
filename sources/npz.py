"""The ``npz`` source: snapshots saved with :meth:`maxforce.Contacts.save`, one per file.

``maxforce.load("npz", "run/*.npz")`` reads them back in natural file order; the format is
described in :mod:`maxforce.contacts`.
"""
from __future__ import annotations

from maxforce.contacts import Contacts
from maxforce.errors import ArgumentError
from maxforce.registry import expand_spec

__all__ = ["NpzSource", "npz"]


class NpzSource:
    """The registry source ``"npz"`` (see the module docstring)."""

    description = "maxforce's own .npz snapshots (written by Contacts.save)"

    def sniff(self, path, head):
        """An ``.npz`` file (a zip archive: ``PK`` magic)."""
        return path.name.lower().endswith(".npz") and head[:2] == b"PK"

    def iter_load(self, spec, **options):
        """Yield ``Contacts.read(path)`` for each file of ``spec`` (a path, glob, directory or list)."""
        if options:
            raise ArgumentError("load('npz')", "options", sorted(options), "no options",
                                message=f"the npz source takes no options; got {sorted(options)}")
        for p in expand_spec(spec, pattern="*.npz"):
            yield Contacts.read(p)


npz = NpzSource()
