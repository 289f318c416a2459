"""Direction following in unknown maps (the imitation-learning paper): the partial semantic map, frontier actions,
the DAgger-trained policy. Arrives with the next batch of issues; ``routekit.segment.sdc`` already provides the SDCs it reads."""
