"""The mutation fuzzer shared by the source tests, and the rule every reader is held to.

``mutations()`` draws a few byte-level edits (flip, delete, insert, truncate, duplicate or
drop a line) and ``mutate`` applies them to a real file's bytes. ``check_rule`` runs a
reader on the mutated file and asserts issue 12's rule: **the result is right, or the call
raises a ``MaxforceError`` subclass naming what was wrong -- quickly; and no row is lost
without being counted in the provenance.** "Right" for a damaged file means: every
snapshot is a ``Contacts`` with finite forces, ``ft >= 0``, and (where the reader keeps one
contact per row) ``len(snapshot) + sum(provenance.dropped) == provenance.rows_in``.
"""
from __future__ import annotations

import time
import warnings

import numpy as np
from hypothesis import strategies as st

import maxforce
from maxforce import MaxforceError
from maxforce.errors import SourceWarning

__all__ = ["KINDS", "mutations", "mutate", "check_rule", "TIME_BOUND"]

KINDS = ("flip", "delete", "insert", "truncate", "dupline", "dropline")

#: seconds one read of a few-kB mutated file may take (a hang or a quadratic loop fails it;
#: the compiled kernels are warmed up by the real-file tests that run first)
TIME_BOUND = 5.0


def mutations(kinds=KINDS, max_edits=4):
    """Hypothesis strategy: a list of ``(kind, position, bytes)`` edits."""
    return st.lists(st.tuples(st.sampled_from(kinds), st.integers(0, 10**9), st.binary(min_size=1, max_size=4)),
                    min_size=1, max_size=max_edits)


def mutate(data: bytes, muts) -> bytes:
    """``data`` with the edits ``muts`` applied in order (positions wrap around the length)."""
    data = bytearray(data)
    for kind, pos, blob in muts:
        p = pos % max(len(data), 1)
        if kind == "flip":
            data[p:p + len(blob)] = blob
        elif kind == "delete":
            del data[p:p + 5 * len(blob)]
        elif kind == "insert":
            data[p:p] = blob
        elif kind == "truncate":
            del data[p:]
        else:
            lines = bytes(data).split(b"\n")
            k = pos % len(lines)
            lines[k:k + 1] = [lines[k]] * 2 if kind == "dupline" else []
            data = bytearray(b"\n".join(lines))
    return bytes(data)


def check_rule(source, path, *, one_row_per_contact=True, time_bound=TIME_BOUND, **options):
    """Read ``path`` with ``source`` and assert the rule (see the module docstring).

    Returns the snapshots, or the ``MaxforceError`` raised.
    """
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SourceWarning)
        try:
            out = maxforce.load(source, path, **options)
        except MaxforceError as e:
            elapsed = time.perf_counter() - t0
            assert elapsed < time_bound, f"{source}: {elapsed:.2f} s to fail on {path}"
            msg = str(e)
            assert msg and len(msg) < 2000
            if getattr(e, "file", None) is not None:
                assert str(path) in msg  # the file is named
            return e
    elapsed = time.perf_counter() - t0
    assert elapsed < time_bound, f"{source}: {elapsed:.2f} s to read {path}"
    for s in out:
        assert isinstance(s, maxforce.Contacts)
        assert s.fn.shape == s.ft.shape
        assert np.all(np.isfinite(s.fn)) and np.all(np.isfinite(s.ft)) and np.all(s.ft >= 0)
        p = s.provenance
        assert all(v > 0 for v in p.dropped.values()), p.dropped
        if one_row_per_contact and p.rows_in is not None:
            assert len(s) + sum(p.dropped.values()) == p.rows_in, (len(s), p.dropped, p.rows_in, p.file, p.lines)
    return out
