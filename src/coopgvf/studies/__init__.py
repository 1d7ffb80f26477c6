"""The commands that study the field with scenarios: parameter sweeps and field portraits.

- :mod:`.sweep`: many runs of one scenario with some values varied, on Dask (``coopgvf sweep``);
- :mod:`.portraits`: the ordinary field against the non-singular one (``coopgvf field``).

It imports :mod:`coopgvf.scenario` and below; never :mod:`coopgvf.flight` nor the CLI.
"""
