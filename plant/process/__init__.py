"""The simulator process (glue): the simulator on the HIL link (``simulator_link``) or on
ArduPilot's JSON link (``simulator_json``, ``ardupilot_json``). May import all of ``plant``
and ``hil_bridge``; never ``controller`` or ``missions`` (its command line is
``missions.plant_cli``)."""
