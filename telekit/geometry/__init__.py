"""Rigid transforms, camera projection and dense distance grids shared by all stages."""
