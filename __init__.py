"""routekit: natural-language route directions to motion through a building.

The repository's folders install as sub-packages of this one namespace:

- :mod:`routekit.segment`: the front end (tokens, BIO action chunks, the CRF and the rule baseline, exact and
  overlap match, cross-validation, Spatial Description Clauses);
- :mod:`routekit.backend`: maps and motion (``go``, map-constrained decoding, follow-through, SAIL);
- :mod:`routekit.follow`: direction following through unknown maps (the DAgger-trained policy).

``python -m routekit`` runs the command line.

>>> import routekit
>>> isinstance(routekit.__version__, str)
True
"""

__version__ = "0.2.0"
