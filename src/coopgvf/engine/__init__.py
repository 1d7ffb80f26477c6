"""The engine layer: integrating the model over time, and the one result object.

The system of ODEs (:mod:`.system`, :mod:`.vehicle_system`), the solvers (:mod:`.solvers`,
:mod:`.compiled_rk4`, :mod:`.target_trajectory`), the entry points (:mod:`.simulate`), the
communication model (:mod:`.communication`), the JSBSim flight loop (:mod:`.jsbsim_flight`),
and the result (:mod:`.result`, :mod:`.assemble`, :mod:`.derived`, :mod:`.summary`,
:mod:`.flight_measures`).

It imports :mod:`coopgvf.model` and below; never an output, a scenario or a command.
"""
