"""The flight commands: a scenario's guidance flown over MAVLink 2 (on pymavlink).

- :mod:`.link`: what ``coopgvf fly`` and ``coopgvf sitl`` share: pymavlink in MAVLink 2, links,
  modes;
- :mod:`.gate`: the check of everything received (physical ranges, each vehicle's clock,
  the commands of a test vehicle), and the counts of what it refuses;
- :mod:`.signing`: MAVLink 2 message signing (``--signing-key``);
- :mod:`.theta`: the theta exchange between the agents of a formation, each vehicle's
  ``(theta, thetadot, t_sent)`` in one standard ``DEBUG_FLOAT_ARRAY`` message, which
  autopilots route unchanged;
- :mod:`.fly`: ``coopgvf fly``, the guidance sent to vehicles;
- :mod:`.sitl`: ``coopgvf sitl``, the scenario's agents served as MAVLink test vehicles.

It imports :mod:`coopgvf.scenario` and below; never :mod:`coopgvf.studies` nor the CLI.
"""
