"""Where routekit keeps what it derives once and reuses (roadmaps of occupancy grids, the WordNet corpus folder)."""

from __future__ import annotations

import os
from pathlib import Path

import platformdirs

__all__ = ["cache_root"]


def cache_root() -> Path:
    """``$ROUTEKIT_CACHE_DIR`` when set, else the platform's user cache dir for routekit (``~/.cache/routekit``).

    Examples
    --------
    >>> saved = os.environ.get("ROUTEKIT_CACHE_DIR")
    >>> os.environ["ROUTEKIT_CACHE_DIR"] = "/tmp/rk-cache"
    >>> str(cache_root())
    '/tmp/rk-cache'
    >>> _ = os.environ.pop("ROUTEKIT_CACHE_DIR") if saved is None else os.environ.update(ROUTEKIT_CACHE_DIR=saved)
    """
    return Path(os.environ.get("ROUTEKIT_CACHE_DIR") or platformdirs.user_cache_path("routekit"))
