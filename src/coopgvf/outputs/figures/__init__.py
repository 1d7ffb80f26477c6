"""The figures of a run, drawn with matplotlib.

- :mod:`.panels`: the paper's four panels (Figs. 3 and 5) and the flight panels;
- :mod:`.vehicles`: the figure of a vehicle run.
"""
