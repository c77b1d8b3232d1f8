# Parameters of the ir_proximity node (declared in ir_proximity/ir_node.py).
ir_proximity:
  ros__parameters:
    sample_rate: 1000.0           # Hz (thesis 4.1: 1 kHz)
    latency: 0.002                # s from a reading to its delivery (the IR sample age)
    noise_sigma: 0.002            # V
