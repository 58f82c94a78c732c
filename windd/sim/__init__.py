"""windd.sim — the SITL-style simulated multirotor.

Physics half: ``airframes`` (hidden truth), ``aero``, ``wind_field``, ``dynamics``,
``controller``, ``trajectories``, ``sensors``, ``scenarios``, ``vehicle`` (``SimVehicle``,
the contract the MAVLink personality and the CLI build on) and ``record`` (offline arrays).
"""
