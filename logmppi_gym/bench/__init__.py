"""Benchmarks (``logmppi-gym bench``): the controller, episode, env and soak cases in
:mod:`.cases`, and the other implementations timed beside ours in :mod:`.peers`. One JSON line
per case."""
