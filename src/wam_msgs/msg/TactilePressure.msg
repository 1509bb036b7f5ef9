float64[] pressure
int32[] normalized_pressure
