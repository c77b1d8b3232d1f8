# Parameters of the ir_proximity node (declared in ir_proximity/ir_node.py).
ir_proximity:
  ros__parameters:
    sample_rate: 1000.0           # Hz (thesis 4.1: 1 kHz)
    samples_per_message: 5        # 1 kHz samples in 200 Hz messages
    noise_sigma: 0.002            # V
    real_time_factor: 0.0
