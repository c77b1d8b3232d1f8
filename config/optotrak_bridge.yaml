# Parameters of the optotrak_bridge node (declared in optotrak_bridge/bridge_node.py).
optotrak_bridge:
  ros__parameters:
    source: sim                   # sim | csv
    sample_rate: 1000.0           # Hz (thesis 3.3: "over 1000 Hz")
    marker_samples_per_message: 10   # samples per /optotrak/markers message (raw data, 100 Hz messages)
    latency: 0.002                # s from measurement to delivery (simulated time)
    noise_sigma: 0.0001           # m per axis (0.1 mm)
    marker_distances: [0.15, 0.25]   # m from the ball centre along the stick
    receivers: [1.6, -0.45, 1.2, 1.6, 0.0, 1.2, 1.6, 0.45, 1.2]   # m, three receivers of the camera bar
    occlusion: true
    occlusion_rate: 250.0         # Hz, line-of-sight tests against the arm
