"""Transmission control: PID, calibration tables, launch/creep/shift logic, driver."""
