"""The outputs layer: a run's files and pictures, written from a result and read back.

The data files (:mod:`.run_data`, :mod:`.netcdf_encoding`), the figures (:mod:`.figures`),
animations (:mod:`.animation`), the HTML view (:mod:`.view`), exports to other tools'
formats (:mod:`.export`), a saved run as a whole (:mod:`.saved_run`) and what every picture
shares (:mod:`.presentation`).

It imports :mod:`coopgvf.engine` and below; it never reads a scenario.
"""
