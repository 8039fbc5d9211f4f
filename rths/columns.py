"""Names of the results-table columns that several modules need (kept import-free)."""

INDICATOR_COLUMNS = ["j1_delay_ms", "j2_nrms_pct", "j3_peak_pct", "ate_max_mm", "ate_mean_mm"]
# timings: measurements of an execution, the only columns that differ between identical runs
MEASUREMENT_COLUMNS = ("wall_s", "kernel_s", "indicators_s")
# a run that reached the actuator's capacity (plant.capacity): the limit and the value that reached it
CAPACITY_COLUMNS = ("capacity_limit", "capacity_value")
# J1-J3 of the true piston position, beside those of the recorded reading (a run whose sensors measure)
TRUE_COLUMNS = {"j1_delay_ms": "j1_delay_true_ms", "j2_nrms_pct": "j2_nrms_true_pct", "j3_peak_pct": "j3_peak_true_pct"}
