"""MAVLink 2 messages of coopgvf (on pymavlink).

:mod:`coopgvf.mavlink.theta` is the theta exchange between the agents of a formation flown over
MAVLink: each vehicle's ``(theta, thetadot, t_sent)`` in one standard ``DEBUG_FLOAT_ARRAY``
message, which autopilots route unchanged.
"""
