# Encoder presets for control.sensors (select one by name, e.g. --set control.sensors=realistic,
# or write a mapping with these keys under control.sensors). Angles in rad; counts per turn of
# the shaft the encoder sits on (motor: per motor turn; output: per joint turn).
ideal:
  # The report: the controller reads MuJoCo's exact angles and velocities.
  motor_counts_per_turn: {value: null, unit: 1/rev, source: "report: exact motor angle"}
  output_counts_per_turn: {value: null, unit: 1/rev, source: "report: exact link angle"}
  motor_noise_std: {value: 0.0, unit: rad, source: "report: no noise"}
  output_noise_std: {value: 0.0, unit: rad, source: "report: no noise"}
  estimator: exact
  process_noise_motor_torque:
    value: [1.0e-2, 1.0e-2, 1.0e-2, 1.0e-2, 1.0e-2, 1.0e-2]
    unit: Nm
    source: "unused with estimator: exact (the realistic preset's values)"
  process_noise_link_torque:
    value: [300.0, 100.0, 100.0, 0.1, 0.1, 0.1]
    unit: Nm
    source: "unused with estimator: exact (the realistic preset's values)"
  seed: 0

realistic:
  # A UR5 CB3 joint carries two encoders: one on the motor shaft (commutation, speed) and an
  # absolute one on the joint output. Universal Robots publish no resolutions; industrial
  # encoders of this kind have 2^14 .. 2^20 counts per turn. ASSUMED values below.
  motor_counts_per_turn:
    value: 16384
    unit: 1/rev
    source: "assumption: 14-bit motor encoder (2^14 counts per motor turn; low end of the 2^14..2^20 typical of servo motors); 3.8e-6 rad at the joint with N = 100"
  output_counts_per_turn:
    value: 262144
    unit: 1/rev
    source: "assumption: 18-bit absolute output encoder (2^18 counts per joint turn, 2.4e-5 rad)"
  motor_noise_std:
    value: 1.9e-4
    unit: rad
    source: "assumption: 0.5 count of the motor encoder (2 pi / 2^14 / 2), electrical noise / interpolation jitter"
  output_noise_std:
    value: 1.2e-5
    unit: rad
    source: "assumption: 0.5 count of the output encoder (2 pi / 2^18 / 2)"
  estimator: kalman
  process_noise_motor_torque:
    value: [1.0e-2, 1.0e-2, 1.0e-2, 1.0e-2, 1.0e-2, 1.0e-2]
    unit: Nm
    source: "Kalman design choice: the unmodelled motor torque, of the order of the Coulomb friction at the motor (1.15 Nm / N = 0.0115 Nm); joint 6: 1 Nm and above makes the filter fast enough to alias the wrist-3 spring mode (coupled check unstable)"
  process_noise_link_torque:
    value: [300.0, 100.0, 100.0, 0.1, 0.1, 0.1]
    unit: Nm
    source: "Kalman design choice: the unmodelled link torque (the other joints' coupling and the controller's J_i being 1.7-9 x M_kk along the path). Tuned with the coupled check and the joint loops of ur5-hd analyze frequency: joints 1-3 at 1 Nm are unstable on the coupled arm (|z| 1.009), at 10 Nm with one period of delay (1.007); 100 Nm is stable with and without delay, and joint 1 needs 300 Nm for its own loop (J_1 = M_11 along the path, one period of delay) to be stable"
  seed: 0
