"""What every layer needs and none of them is about: routekit's plumbing.

- :mod:`~routekit.segment.plumbing.errors`: the library's exceptions (``FILE:LINE: problem``) and warnings;
- :mod:`~routekit.segment.plumbing.atomic_write`: outputs that appear whole or not at all;
- :mod:`~routekit.segment.plumbing.disk_cache`: the on-disk cache of derived data (roadmaps, place graphs);
- :mod:`~routekit.segment.plumbing.parallel`: joblib tasks on local processes or a Dask cluster, with progress;
- :mod:`~routekit.segment.plumbing.cli`: the ``routekit`` command-line framework (sub-command discovery,
  path checks, ``--jobs``, Ctrl-C, and the one place that turns an exception into a one-line message).

It lives under ``segment/`` because the repository's top-level layout is fixed (``segment/``, ``backend/``,
``follow/``), and ``segment`` is the bottom layer, so all three may import it; it imports no other routekit
module (``tests/test_layering.py`` checks that).
"""
