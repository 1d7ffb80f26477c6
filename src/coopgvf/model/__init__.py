"""The model layer: the mathematics of the guidance, with no time integration and no files.

Paths (:mod:`.paths`), formulas (:mod:`.formula`), rotations, transformations (:mod:`.transforms`),
the targets' kinematics (:mod:`.targets`), the guiding field (:mod:`.field`), the formation and its
consensus (:mod:`.formation`), scalar measures (:mod:`.metrics`), the vehicle models
(:mod:`.vehicles`), the on-board controller (:mod:`.controller`) and the compiled core it and
the engine share (:mod:`.compiled`, C sources beside it), the local geodetic frame
(:mod:`.geodesy`) and JSBSim's aircraft with their autopilot (:mod:`.flight_dynamics`).

It imports :mod:`coopgvf.base` and :mod:`coopgvf.errors` only.
"""
