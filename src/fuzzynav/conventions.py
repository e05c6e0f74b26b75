"""Frames, units and table names used everywhere in fuzzynav.

Frames
------
Body frame b: x forward, y right, z down (FRD). Navigation frame n: local tangent plane,
north, east, down (NED), origin at the first reference fix or the first sample.

Attitude
--------
Euler angles roll φ, pitch θ, yaw ψ, rotation order yaw-pitch-roll (ZYX); yaw from north, clockwise
positive, wrapped to (-π, π]. A rotation matrix from frame b to frame a is ``C_ab``; a vector v
expressed in frame a is ``v_a``.

Sensors
-------
Accelerometers measure specific force f = a - g: at rest and level ``f_b = (0, 0, -g)``. Gyros
measure the body rate ω_b. The magnetometer measures the magnetic flux density in µT.

Units
-----
SI everywhere inside the code (s, m, m/s, m/s², rad, rad/s) and µT for the magnetometer. Degrees
appear only where a person reads them (CLI tables, plots, reports). Readers convert at the edge.
"""

from __future__ import annotations

#: Standard gravity (m/s²), used for unit conversion from g and as the simulator's gravity.
STANDARD_GRAVITY = 9.80665

#: Columns of the canonical IMU log (``imu.csv``); the magnetometer columns are optional.
IMU_TIME = "t"
ACC_COLUMNS = ("acc_x", "acc_y", "acc_z")
GYR_COLUMNS = ("gyr_x", "gyr_y", "gyr_z")
MAG_COLUMNS = ("mag_x", "mag_y", "mag_z")
IMU_REQUIRED = (IMU_TIME, *ACC_COLUMNS, *GYR_COLUMNS)
IMU_COLUMNS = (*IMU_REQUIRED, *MAG_COLUMNS)

#: Columns of the canonical reference (``reference.csv``, GNSS at about 1 Hz).
REFERENCE_COLUMNS = ("t", "lat", "lon", "north", "east", "alt", "speed", "course")

#: Columns of the simulator's truth (``truth.csv``) at the IMU rate.
TRUTH_COLUMNS = ("t", "roll", "pitch", "yaw", "speed", "north", "east", "moving")

#: Columns of the estimator's output (``estimates.csv``).
ESTIMATE_COLUMNS = ("t", "roll", "pitch", "yaw", "speed", "north", "east", "rating", "moving")
