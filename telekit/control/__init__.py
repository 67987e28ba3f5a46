"""Collision-aware MPPI, potential-field assistance and the shared/autonomous modes."""
