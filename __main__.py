"""``python -m routekit``: the command line, as the ``routekit`` script runs it."""

from routekit.segment.plumbing.cli import run

if __name__ == "__main__":
    run()
