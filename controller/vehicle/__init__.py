"""The vehicle process (glue): the flight core on the HIL link (``process``) and its ground
link to MAVSDK / QGroundControl (``ground_link*``). May import all of ``controller`` and
``hil_bridge``; never ``plant`` or ``missions`` (its command line is ``missions.vehicle_cli``)."""
