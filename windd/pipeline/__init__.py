"""The shared log → tick-aligned samples → core estimate path, with ground-truth loading and
the input-data errors; used by both :mod:`windd.calib` and :mod:`windd.evaluation`."""
