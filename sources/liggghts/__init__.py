"""LIGGGHTS / LAMMPS ``dump local`` files of ``compute pair/gran/local`` and ``wall/gran/local``.

Facts about LIGGGHTS 3.8's output (checked against the Debian ``liggghts`` program with the
scripts in ``tests/data_liggghts``):

* The ``ITEM: ENTRIES c_ID[1] ... c_ID[k]`` header carries no quantity names.
* Columns come in the compute's fixed internal order, whatever order the keywords were typed
  in: ``pos`` (6) ``vel`` (6) ``id`` (3) ``force`` (3) ``force_normal`` (3)
  ``force_tangential`` (3) ``torque`` (3) ``history`` (3 for ``tangential history``)
  ``contactArea`` (1) ``delta`` (1) ``contactPoint`` (3) ``heatFlux`` (1); only the requested
  blocks are present. With no keywords the set is ``pos vel id force torque history contactArea``.
* Pair rows: ``pos`` = x1 (remapped into the box), x2 (remapped); ``id`` = id1, id2, periodic
  flag; ``force`` = force on id1 from id2 (repulsive: ``F . (x1 - x2) > 0``);
  ``force_normal`` = ``(F . n) n`` with ``n`` the unit vector from 1 to 2.
* Wall rows (``wall/gran/local``): ``pos`` = contact point, particle centre; ``id`` = wall-mesh
  index, triangle id, particle id; ``force`` = force on the particle from the wall;
  ``contactPoint`` is printed as zeros (the contact point is in ``pos``).
* Every value, ids included, is printed with 6 significant digits (ids above 999999 lose
  digits), and lines end with a trailing space. Only one ``pair/gran/local`` compute may exist
  per run.

Mapping to :class:`maxforce.Contacts`: ``i`` = id1 (walls: the particle), ``j`` = id2 (walls:
the mesh index); ``branch`` = x2 - x1 minimum-imaged along periodic box directions (walls:
contact point - particle centre); ``force`` = the force exerted by i on j (``-F``).
``fn`` = ``-(F . n)`` (compressive positive) and ``ft = |F x n|``, with ``n`` the unit branch
vector; when ``force_normal`` and ``force_tangential`` are present they are used instead. The
6-digit positions limit the accuracy of a decomposition from the total force: the Coulomb
ratio ``ft/(mu fn)`` is then good to ~1e-3.
"""
from __future__ import annotations

from dataclasses import replace


from maxforce.contacts import Contacts, Provenance, concatenate
from maxforce.errors import ArgumentError, SourceError
from maxforce.registry import expand_spec

from .._checks import Repeats, choice, count, friction, positive


from .atoms import _AtomsIndex, iter_atoms
from .dump import CHUNK_ROWS, _iter_files, _Lookahead
from .script import BLOCKS, DEFAULT_KEYWORDS, UNIT_STYLES, columns, find_deck, keywords_from_script, sniff

__all__ = ["description", "iter_load", "sniff", "find_deck", "iter_atoms", "columns", "keywords_from_script", "BLOCKS",
           "DEFAULT_KEYWORDS"]

description = "LIGGGHTS/LAMMPS dump local of compute pair/gran/local or wall/gran/local (.gz ok, many steps per file)"


def iter_load(spec, *, keywords=None, input_script=None, wall=None, walls=None, atoms=None, mu=None,
              volume=None, units=None, timestep=None, history_size=3, errors="raise", duplicates="raise",
              empty="keep", chunk_rows=CHUNK_ROWS):
    """Stream the snapshots of LIGGGHTS ``dump local`` file(s).

    Parameters
    ----------
    spec : path, glob pattern, directory, or list of them
        Dump files, read in natural order (``pair500`` before ``pair1000``); ``.gz`` is fine.
    keywords : str or sequence, optional
        The ``compute pair/gran/local`` keywords as typed (``"pos id force"``). Default: read
        from ``input_script``, else LIGGGHTS' default set, else (a count the default set does
        not give) the layout the column count fixes (:func:`~.script.infer_layout`; noted).
    input_script : path, optional
        The LIGGGHTS input script; supplies keywords (matched by the compute id in the
        ``ENTRIES`` header), ``timestep``, ``units`` and ``mu`` when not given.
    wall : bool, optional
        The files are ``wall/gran/local`` dumps (default: from the script's compute style).
    walls : path, glob or list, optional
        ``wall/gran/local`` dumps to merge into the pair snapshots, matched by time step
        (same ``keywords`` unless the script says otherwise). Wall rows are marked in ``wall``.
    atoms : path, glob or list, optional
        Per-atom ``dump custom`` files (columns ``id`` and ``x y z``, ``xu yu zu`` or
        ``xs ys zs``; ``radius`` if present), matched by time step. They supply the branch
        vectors when the local dump lacks ``pos`` (it then needs ``id``), and the radii
        (``extra["radius_i"]``, ``extra["radius_j"]``).
    mu : float, optional
        Friction coefficient for the metadata.
    volume : float or "box", optional
        Volume for the stress and pressure. Default: the box volume when the box is periodic
        in all directions, else none (pressure unknown). ``"box"`` forces the box volume.
    units : str or dict, optional
        LAMMPS unit style (``"si"``, ``"cgs"``) or a mapping; default from the script, else ``"si"``.
    timestep : float, optional
        Time-step length; ``time = step * timestep``.
    history_size : int
        Width of the ``history`` block (3 for ``tangential history``).
    errors : {"raise", "warn"}
        ``"warn"``: skip malformed rows, yield truncated snapshots, and emit one counted
        ``SourceWarning`` per file; the provenance records what was dropped.
    duplicates : {"raise", "keep", "first"}
        What to do when a time step appears twice.
    empty : {"keep", "skip", "raise"}
        Snapshots with zero entries (e.g. step 0 of a compression).
    """
    choice("errors", errors, ("raise", "warn"))
    choice("duplicates", duplicates, ("raise", "keep", "first"))
    choice("empty", empty, ("keep", "skip", "raise"))
    chunk_rows = count("chunk_rows", chunk_rows)
    history_size = count("history_size", history_size, minimum=0, maximum=1024)
    if keywords is not None:
        columns(keywords, history_size=history_size)  # a bad keyword fails here, before any file
    if volume is not None and not (isinstance(volume, str) and volume == "box"):
        volume = positive("volume", volume)
    script = keywords_from_script(input_script) if input_script is not None else None
    mu_note = None
    if script is not None:
        mu_note = script["mu_note"] if mu is None else None
        mu = script["mu"] if mu is None else mu
        timestep = script["timestep"] if timestep is None else timestep
        units = script["units"] if units is None else units
    mu = friction(mu)
    timestep = None if timestep is None else positive("timestep", timestep)
    units = "si" if units is None else units
    if not isinstance(units, (str, dict)):
        raise ArgumentError("load('liggghts')", "units", units, "a LAMMPS unit style or a dict",
                            message=f"units must be a LAMMPS unit style ({', '.join(UNIT_STYLES)}) or a dict; got {units!r}")
    if isinstance(units, str):
        if units not in UNIT_STYLES:
            raise ArgumentError("load('liggghts')", "units", units, "a unit style known to the reader, or a dict",
                                message=f"unit style {units!r} not known to the reader ({', '.join(UNIT_STYLES)}); pass units= as a dict")
        units = UNIT_STYLES[units]
    opts = dict(keywords=keywords, script=script, wall=wall, mu=mu, volume=volume, units=units,
                timestep=timestep, history_size=history_size, errors=errors, empty=empty,
                chunk_rows=chunk_rows, atoms=None if atoms is None else _AtomsIndex(iter_atoms(atoms)))
    seen: set[int] = set()
    repeats = Repeats(str(spec) if isinstance(spec, (str, bytes)) or hasattr(spec, "__fspath__") else "liggghts dumps",
                      "time step")
    wall_iter = None
    if walls is not None:
        wopts = dict(opts, wall=True, empty="keep")
        wall_iter = _Lookahead(_iter_files(expand_spec(walls), wopts))
    for snap in _iter_files(expand_spec(spec), opts):
        if snap.step is not None and snap.step in seen:
            if duplicates == "raise":
                p = snap.provenance
                raise SourceError(f"time step {snap.step} appears twice; pass duplicates='keep' or 'first'",
                                  file=p.file, line=p.lines[0] if p.lines else None, reason="duplicate_frame",
                                  step=snap.step)
            if duplicates == "first":
                repeats.add(snap.step, len(snap))
                continue
        seen.add(snap.step)
        if wall_iter is not None:
            snap = _merge_walls(snap, wall_iter)
        if len(snap) == 0 and empty != "keep":
            if empty == "skip":
                continue
            p = snap.provenance
            raise SourceError(f"snapshot at step {snap.step} has no contacts (pass empty='keep' or 'skip')",
                              file=p.file, line=p.lines[0] if p.lines else None, reason="empty", step=snap.step)
        if mu_note:   # which entry of a friction matrix was taken, or why none was
            snap = replace(snap, provenance=snap.provenance.with_note(mu_note))
        yield snap
    repeats.warn()


def _merge_walls(snap: Contacts, walls: _Lookahead) -> Contacts:
    w = walls.peek()
    while w is not None and w.step is not None and snap.step is not None and w.step < snap.step:
        walls.pop()
        w = walls.peek()
    if w is None or w.step != snap.step:
        raise SourceError(f"no wall/gran/local snapshot for time step {snap.step} (walls= files must share the pair dumps' steps)",
                          file=snap.provenance.file, reason="walls_mismatch", step=snap.step)
    walls.pop()
    both = concatenate([snap, w], same_packing=True)
    note = f"merged {len(w)} wall contacts from {w.provenance.file}"
    prov = Provenance("liggghts", file=snap.provenance.file, lines=snap.provenance.lines,
                      rows_in=(snap.provenance.rows_in or 0) + (w.provenance.rows_in or 0),
                      dropped={**w.provenance.dropped, **snap.provenance.dropped},
                      notes=snap.provenance.notes + (note,), options=snap.provenance.options,
                      parts=(snap.provenance, w.provenance))
    # the pressure is recomputed from both kinds of contact when the volume is known
    return replace(both, provenance=prov)
