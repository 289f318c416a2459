"""A Stata-style floor directory's map as a metric semantic map (Kollar, Tellex, Roy & Roy 2010's floors).

One module per part of the floor: :mod:`~routekit.backend.stata.tags` (the objects and regions of ``map/*.tag``),
:mod:`~routekit.backend.stata.roadmap_cache` (the occupancy grid's roadmap, cached on disk),
:mod:`~routekit.backend.stata.floor_map` (the loader: :func:`~routekit.backend.stata.floor_map.load_stata_map` and
:class:`~routekit.backend.stata.floor_map.StataMap`, with perception), :mod:`~routekit.backend.stata.places` (the
place graph that directions talk about) and :mod:`~routekit.backend.stata.map_figure` (a picture of the map). The
floor's directions and SDC annotations are read by :mod:`routekit.segment.stata`, which the SDC tagger's commands
need without the map.
"""
