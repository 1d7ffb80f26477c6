"""The base layer: what every layer shares that is neither mathematics nor a result.

- :mod:`.limits`: the size limits of one run (memory budget, output samples);
- :mod:`.signals`: SIGTERM handled like SIGINT;
- :mod:`.atomic`: one file written so that it is the old file or the complete new one;
- :mod:`.output_folder`: the folders coopgvf writes into (checked names, a lock, a manifest,
  commits).

It imports only :mod:`coopgvf.errors`.
"""
