"""Mission planning: the calibration pattern's geometry (:mod:`windd.mission.pattern`), the
MAVLink mission items it is flown as, and the files ground stations keep them in
(QGroundControl .plan, QGC WPL 110 .waypoints)."""
