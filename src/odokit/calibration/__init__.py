"""Calibration of systematic (UMBmark, trajectory) and random (noise constants) errors."""
