"""The engine layer: integrating the model over time, and the one result object.

The system of ODEs (:mod:`.system`, :mod:`.vehicle_system`), the solvers (the package
:mod:`.solvers`, :mod:`.compiled_rk4`, :mod:`.target_trajectory`), the checks before a run
(:mod:`.checks`), the entry points (:mod:`.simulate`), the communication model
(:mod:`.communication`), the JSBSim flight loop (:mod:`.jsbsim_flight`), and the result
(:mod:`.result`, :mod:`.assemble`, :mod:`.derived`, :mod:`.summary`, :mod:`.flight_measures`).

It imports :mod:`coopgvf.model` and below; never an output, a scenario or a command. Inside it,
the entry points call downwards only (the ``engine`` contract of ``pyproject.toml``): the
JSBSim flight loop, then :mod:`.simulate` and :mod:`.communication`, then :mod:`.checks`, then
the machinery (solvers, result, system).
"""
