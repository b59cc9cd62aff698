"""maxforce's built-in force sources, installed as the import package ``maxforce_sources``.

Each is registered in the ``maxforce.sources`` entry-point group (``pyproject.toml``) and
reached only through :mod:`maxforce.registry`: ``liggghts``, ``mercurydpm``, ``table`` (:mod:`.tables`),
``pegs`` (:mod:`.pegs`) and ``npz`` (:mod:`.npz`) read files; ``driver`` (:mod:`.driver`)
runs a :class:`maxforce.Scene`.
"""
