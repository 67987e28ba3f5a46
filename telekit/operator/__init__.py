"""Calibration-free operator tracking from RGB-D: landmarks, body frame, filter, commands."""
