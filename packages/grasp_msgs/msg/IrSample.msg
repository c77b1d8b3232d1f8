# One simultaneous reading of every fingertip IR proximity sensor.
# Array index i refers to sensor i of the enclosing IrProximity.sensor_ids.

# Time the receivers were sampled (sim or wall clock, as the header of the enclosing frame).
builtin_interfaces/Time stamp

# Receiver output voltage of each sensor, in volts, after the sensor's amplifier.
# Meaningful only where in_range[i] is true; NaN marks a reading the driver could not take.
float32[] voltage

# True where the reading lies inside the sensor's calibrated working range
# (object distance 5-100 mm along the sensor axis, voltage inside the electrical range).
bool[] in_range
