"""Calibration-free operator tracking from RGB-D: body frame, filtering, commands, gestures."""
